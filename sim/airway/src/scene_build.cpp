// build_airway_scene: the anatomy, bodies, instruments and collision set-up compiled into one particle Model.
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>

#include "anatomy_layout.hpp"
#include "eti/airway/patient_mesh.hpp"
#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/geometry/sdf_grid.hpp"
#include "eti/sim/builder.hpp"
#include "scene_parts.hpp"

namespace eti::airway {
using Eigen::Vector3d;
using sim::Phase;
using sim::Stiffness;

namespace {
constexpr double kTissueDensity_kg_per_m3 = 1050.0;
constexpr double kDegree = std::numbers::pi / 180.0;
// Finer than 0.5 mm is millions of particles; coarser than 3 mm leaves the 2.3-2.8 mm tracheal wall and the
// epiglottis leaf without particles.
constexpr double kMinParticleSpacing_m = 0.0005;
constexpr double kMaxParticleSpacing_m = 0.003;
// Sampling grid of the saliva's lumen shell (fine enough for the 2.3-3 mm lumens at any lattice).
constexpr double kLumenShellGridSpacing_m = 0.0011;
// Tissue closer than this many lattice spacings to bone, or this many spacings from the outer face of its wall, is
// pinned (seed 5.4.2: tissue near bone follows the skeleton; the wall's outer layer is held by the rest of the body).
constexpr double kBoneReach = 1.0;
constexpr double kPinnedWallLayers = 1.2;

// Lattice points of a region (regular grid of `spacing` over `box`) where `inside` holds.
template <typename Inside>
std::vector<Vector3d> lattice(const geometry::Aabb& box, double spacing, Inside inside) {
  std::vector<Vector3d> points;
  const Eigen::Vector3i n = (box.extent() / spacing).array().floor().cast<int>() + 1;
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        const Vector3d p = box.min + spacing * Vector3d(i, j, k);
        if (inside(p)) points.push_back(p);
      }
  return points;
}

geometry::Aabb bounds_of(const std::vector<Vector3d>& points, double pad) {
  geometry::Aabb box;
  for (const Vector3d& p : points) box.expand(p);
  return box.inflated(pad);
}

// A signed distance grid sampled from an implicit over `box`.
template <typename Field>
std::shared_ptr<const geometry::SignedDistanceGrid> sample_grid(const geometry::Aabb& box, double spacing,
                                                                Field field) {
  const Eigen::Vector3i n = (box.extent() / spacing).array().ceil().cast<int>() + 1;
  std::vector<double> values(static_cast<std::size_t>(n.prod()));
  std::size_t index = 0;
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) values[index++] = field(box.min + spacing * Vector3d(i, j, k));
  return std::make_shared<const geometry::SignedDistanceGrid>(box.min, spacing, n, std::move(values));
}

// The lattice spacing: the build option, else the scene's resolution, else the preset's (ANATOMY.md).
double resolved_particle_spacing_m(const schema::SceneDescription& description, const SceneBuildOptions& options,
                                   double preset_spacing_m) {
  double spacing_m = preset_spacing_m;
  std::string source = "the preset's";
  if (options.particle_spacing_m != 0.0) {
    spacing_m = options.particle_spacing_m;
    source = "the build option's";
  } else if (description.resolution.particle_spacing_m != 0.0) {
    spacing_m = description.resolution.particle_spacing_m;
    source = "resolution.particle_spacing_mm";
  } else if (description.resolution.spacing_scale != 0.0) {
    spacing_m = preset_spacing_m * description.resolution.spacing_scale;
    source = "resolution.spacing_scale x the preset's";
  }
  if (!(spacing_m >= kMinParticleSpacing_m && spacing_m <= kMaxParticleSpacing_m))
    throw Error(fmt::format("scene: particle spacing {:.3g} mm ({}) is outside [{}, {}] mm", 1e3 * spacing_m, source,
                            1e3 * kMinParticleSpacing_m, 1e3 * kMaxParticleSpacing_m));
  return spacing_m;
}

ControlRange limit(const schema::ControlRange& scene_range, double physical_min_deg, double physical_max_deg) {
  ControlRange range;
  range.min_rad = std::max(scene_range.min_deg, physical_min_deg) * kDegree;
  range.max_rad = std::min(scene_range.max_deg, physical_max_deg) * kDegree;
  if (range.max_rad < range.min_rad) range.max_rad = range.min_rad;
  return range;
}

// Channels per body (seed 5.5): the blade capsules hit `soft`; the thick blade SDF hits `ett`; the inward-offset body
// SDF hits `body_sdf` (ETT, tongue, saliva); bodies collide with each other through `particles`.
Phase phase_of(Body body) {
  Phase phase;
  phase.group = static_cast<std::int32_t>(body);
  switch (body) {
    case Body::tissue:
      phase.channels = channel::soft | channel::particles | channel::suction;
      break;
    case Body::tongue:
      phase.channels = channel::soft | channel::body_sdf | channel::particles | channel::suction;
      break;
    case Body::epiglottis:
      phase.channels = channel::soft | channel::particles;
      break;
    case Body::ett:
      phase.channels = channel::ett | channel::body_sdf | channel::particles;
      break;
    case Body::saliva:
      phase.channels = channel::body_sdf | channel::particles | channel::suction;
      phase.flags = sim::phase_flags::fluid;
      break;
    default:
      phase.channels = 0;
      break;  // bones: kinematic, they touch nothing
  }
  return phase;
}

// What the build stages share: the scene being filled, the model builder, the anatomy's layout and the lattice.
struct SceneBuild {
  AirwayScene& scene;
  sim::ModelBuilder& builder;
  const detail::AnatomyLayout& layout;
  double h;              // lattice spacing (m)
  double particle_mass;  // kg per lattice particle

  std::int32_t frame_of(Carrier carrier) const {
    const FrameIndices& frames = scene.frames;
    return carrier == Carrier::head ? frames.head : (carrier == Carrier::mandible ? frames.mandible : frames.table);
  }
  ParticleRange range_from(std::size_t first) const {
    return ParticleRange{static_cast<std::int32_t>(first), static_cast<std::int32_t>(builder.particle_count() - first)};
  }
  // The tissue particles whose nearest bone is `carrier`.
  std::vector<Vector3d> tissue_carried_by(Carrier carrier) const {
    std::vector<Vector3d> region;
    for (std::int32_t i = scene.bodies.tissue.first; i < scene.bodies.tissue.end(); ++i) {
      const Vector3d& p = builder.position(i);
      if (layout.nearest_bone(p) == carrier) region.push_back(p);
    }
    return region;
  }
};

AnatomyParameters scene_anatomy_parameters(const schema::SceneDescription& description,
                                           const SceneBuildOptions& options) {
  if (description.patient_preset != "term" && description.patient_preset != "preterm")
    throw Error("scene: patient preset '" + description.patient_preset + "' is not term or preterm");
  const PatientPreset preset = description.patient_preset == "preterm" ? PatientPreset::preterm : PatientPreset::term;
  AnatomyParameters parameters = anatomy_parameters(preset, description.difficulty.tongue_scale);
  parameters.particle_spacing_m = resolved_particle_spacing_m(description, options, parameters.particle_spacing_m);
  return parameters;
}

// The procedural anatomy with the patient's replacement meshes and landmarks.
Anatomy scene_anatomy(const schema::SceneDescription& description, const AnatomyParameters& parameters) {
  std::vector<PartReplacement> replacements;
  for (const schema::PatientMesh& mesh : description.patient_meshes) replacements.push_back(read_patient_mesh(mesh));
  Anatomy anatomy = build_anatomy(parameters, 0.0015 * parameters.layout_scale, std::move(replacements));
  apply_patient_landmarks(anatomy.landmarks, description.patient_landmarks);
  check_patient_lumen(anatomy);
  return anatomy;
}

void configure_solver(const schema::SceneDescription& description, double h, sim::SolverSettings& settings) {
  settings.frame_dt_s = description.solver.dt_s;
  settings.substeps = description.solver.substeps;
  settings.iterations = description.solver.iterations;
  settings.gravity_m_per_s2 = Vector3d(description.solver.gravity_m_per_s2[0], description.solver.gravity_m_per_s2[1],
                                       description.solver.gravity_m_per_s2[2]);
  settings.damping_per_s = description.solver.damping_per_s;
  settings.particle_radius_m = 0.5 * h;
  settings.particle_collision_margin_m = 0.25 * h;
  settings.particle_friction = 0.2;
  settings.inverted_clusters = sim::InvertedClusterPolicy::recover;
  settings.max_speed_m_per_s = 50.0;
}

// Kinematic frames: the skeleton at rest (identity: the anatomy is built in the rest pose), then the instruments the
// scene declares, parked above the face.
void add_frames(SceneBuild& b) {
  AirwayScene& scene = b.scene;
  const schema::SceneDescription& description = scene.description;
  FrameIndices& frames = scene.frames;
  const auto add_frame = [&](const Pose& pose) {
    scene.rest_frame_poses.push_back(pose);
    return b.builder.add_frame(pose);
  };
  frames.table = add_frame(Pose::identity());
  frames.head = add_frame(Pose::identity());
  frames.mandible = add_frame(Pose::identity());
  const Vector3d oral = b.layout.oral_direction;
  const Vector3d above_mouth = scene.anatomy.landmarks.mouth_entry_m - 0.06 * oral;
  const auto pointing = [&](const Vector3d& from) {
    Pose pose;
    pose.position = from;
    pose.orientation = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitX(), oral.normalized());
    return pose;
  };
  if (description.laryngoscope) {
    scene.laryngoscope = laryngoscope_geometry(blade_from_name(description.laryngoscope->blade));
    // Blade along the oral axis, well clear of the tissue.
    frames.laryngoscope = add_frame(pointing(above_mouth - 0.05 * oral));
  }
  if (description.ett) {
    scene.ett = ett_geometry(description.ett->inner_diameter_mm);
    // Parked 3 cm to the side of the laryngoscope's axis (on it, the thickened blade SDF shoved the tube at 5 m/s on
    // the first frame), the suction catheter is on the other side.
    frames.ett_connector = add_frame(pointing(above_mouth - scene.ett->length_m * oral - Vector3d(0.0, 0.03, 0.0)));
  }
  if (description.suction) {
    scene.suction = suction_geometry();
    frames.suction =
        add_frame(pointing(above_mouth - 0.04 * oral + Vector3d(0.0, 0.03, 0.0) - scene.suction->length_m * oral));
  }
}

// Bones: the layer of lattice points within reach of the tissue (the rest of a bone touches nothing), kinematic on
// their frames. Rigid by construction: no cluster needed.
void add_bone(SceneBuild& b, Part part, Body body, ParticleRange& range) {
  const std::size_t first = b.builder.particle_count();
  const detail::AnatomyLayout& layout = b.layout;
  const geometry::Aabb box = detail::part_box(layout, part);
  for (const Vector3d& p : lattice(
           box, b.h, [&](const Vector3d& q) { return layout.part(part, q) < 0.0 && layout.tissue(q) < 1.5 * b.h; })) {
    const std::int32_t id = b.builder.add_particle(p, b.particle_mass, phase_of(body));
    b.builder.bind_to_frame(id, b.frame_of(b.scene.anatomy.part(part).carrier));
  }
  range = b.range_from(first);
}

// Tissue: the lattice points in the walls. Points near bone are pinned to that bone (seed 5.4.2), and so is the outer
// layer of the wall, which the (not simulated) rest of the body holds. Pinned points farther than a cluster radius
// from every free point would only form clusters that never move, so they are left out; pinned points collide with
// nothing (the body SDF stands for the rigid wall).
void add_tissue(SceneBuild& b) {
  const detail::AnatomyLayout& layout = b.layout;
  const double bone_reach = kBoneReach * b.h;
  std::vector<Vector3d> free_points, pinned_points;
  std::vector<Carrier> pinned_carriers;
  for (const Vector3d& p :
       lattice(detail::tissue_bounds(layout), b.h, [&](const Vector3d& q) { return layout.tissue(q) < 0.0; })) {
    const double to_bone = std::min({layout.skull(p), layout.upper_gums(p), layout.mandible(p), layout.neck(p)});
    if (to_bone < bone_reach || layout.lumen(p) > detail::local_wall(layout, p) - kPinnedWallLayers * b.h) {
      pinned_points.push_back(p);
      pinned_carriers.push_back(layout.nearest_bone(p));
    } else {
      free_points.push_back(p);
    }
  }
  const double reach = detail::kTissueClusters.member_radius * b.h;
  const detail::PointGrid free_grid(free_points, reach);
  const std::size_t first = b.builder.particle_count();
  for (const Vector3d& p : free_points) b.builder.add_particle(p, b.particle_mass, phase_of(Body::tissue));
  Phase pinned_phase = phase_of(Body::tissue);
  pinned_phase.channels = 0;
  for (std::size_t i = 0; i < pinned_points.size(); ++i) {
    if (!free_grid.any_within(pinned_points[i], reach)) continue;
    const std::int32_t id = b.builder.add_particle(pinned_points[i], b.particle_mass, pinned_phase);
    b.builder.bind_to_frame(id, b.frame_of(pinned_carriers[i]));
    b.scene.bodies.pinned_tissue.push_back(id);
  }
  b.scene.bodies.tissue = b.range_from(first);
}

// Where a patient's curved leaf has its mid-surface along the leaf's normal through `in_plane`: the middle of the
// first stretch inside its solid, searched in steps of a twentieth of a spacing.
std::optional<double> leaf_mid_surface(const SceneBuild& b, const Vector3d& in_plane) {
  const detail::EllipsoidSolid& leaf = b.layout.epiglottis;
  const double reach = leaf.semi_axes_m.z() + b.h, step = 0.05 * b.h;
  std::optional<double> entered;
  for (double t = -reach; t <= reach; t += step) {
    const bool inside = b.layout.epiglottis_solid(in_plane + t * leaf.axes.col(2)) < 0.0;
    if (inside && !entered) entered = t;
    if (!inside && entered) return 0.5 * (*entered + t - step);
  }
  return entered;
}

// Epiglottis: two layers of particles on the leaf's mid-surface (the leaf is thinner than the lattice), on a grid of
// one spacing in the leaf's plane.
void add_epiglottis(SceneBuild& b) {
  const std::size_t first = b.builder.particle_count();
  const detail::EllipsoidSolid& leaf = b.layout.epiglottis;
  const bool patient_leaf = b.layout.replacement(Part::epiglottis) != nullptr;
  const double h = b.h;
  const int nu = static_cast<int>(std::floor(leaf.semi_axes_m.x() / h));
  const int nv = static_cast<int>(std::floor(leaf.semi_axes_m.y() / h));
  for (int layer = -1; layer <= 1; layer += 2)
    for (int i = -nu; i <= nu; ++i)
      for (int j = -nv; j <= nv; ++j) {
        const double u = i * h, v = j * h;
        Vector3d on_leaf = leaf.center_m + u * leaf.axes.col(0) + v * leaf.axes.col(1);
        if (patient_leaf) {
          const std::optional<double> middle = leaf_mid_surface(b, on_leaf);
          if (!middle) continue;
          on_leaf += *middle * leaf.axes.col(2);
        } else if ((u * u) / (leaf.semi_axes_m.x() * leaf.semi_axes_m.x()) +
                       (v * v) / (leaf.semi_axes_m.y() * leaf.semi_axes_m.y()) >
                   1.0) {
          continue;
        }
        b.builder.add_particle(on_leaf + layer * 0.35 * h * leaf.axes.col(2), b.particle_mass,
                               phase_of(Body::epiglottis));
      }
  b.scene.bodies.epiglottis = b.range_from(first);
}

// Tongue: its own lattice.
void add_tongue(SceneBuild& b) {
  const std::size_t first = b.builder.particle_count();
  const geometry::Aabb box = detail::part_box(b.layout, Part::tongue);
  for (const Vector3d& p : lattice(box, b.h, [&](const Vector3d& q) { return b.layout.tongue_solid(q) < 0.0; }))
    b.builder.add_particle(p, b.particle_mass, phase_of(Body::tongue));
  b.scene.bodies.tongue = b.range_from(first);
}

void add_particles(SceneBuild& b) {
  BodyRanges& bodies = b.scene.bodies;
  add_bone(b, Part::skull, Body::skull, bodies.skull);
  add_bone(b, Part::mandible, Body::mandible, bodies.mandible);
  add_bone(b, Part::neck, Body::neck, bodies.neck);
  add_tissue(b);
  add_epiglottis(b);
  add_tongue(b);
  if (bodies.tongue.count < 8 || bodies.tissue.count < 8 || bodies.epiglottis.count < 4)
    throw Error("scene: the anatomy is too small for the particle spacing");
}

// The blade's capsules, and the thicker blade for the ETT only (seed 5.5), sampled from the capsules.
void add_blade_shapes(SceneBuild& b) {
  const AirwayScene& scene = b.scene;
  sim::ShapeMaterial blade_material;
  blade_material.margin_m = 0.25 * b.h;
  blade_material.static_friction = 0.3;
  blade_material.dynamic_friction = 0.2;
  blade_material.channels = channel::soft;
  // Not swept: the blade stands at the proxy's last non-colliding pose (seed fig. 5.10), which jumps when the proxy
  // frees itself, and carrying tissue along such a jump is not what a blade does (swept, the calibrated expert trial
  // at 5 cm/s ended outside the airway: 660 swept contacts, relative paths up to 22 mm in one substep).
  blade_material.swept = false;
  const std::int32_t frame = scene.frames.laryngoscope;
  for (const PlacedCapsule& capsule : scene.laryngoscope->capsules)
    b.scene.shapes.blade_capsules.push_back(
        b.builder.add_shape(capsule.capsule, capsule.local_pose, blade_material, frame));
  geometry::Aabb box;
  for (const PlacedCapsule& c : scene.laryngoscope->capsules) {
    box.expand(c.local_pose.apply(Vector3d(-c.capsule.half_length_m, 0, 0)));
    box.expand(c.local_pose.apply(Vector3d(c.capsule.half_length_m, 0, 0)));
  }
  const double thick = scene.laryngoscope->ett_blade_thickening_m;
  const auto grid = sample_grid(box.inflated(0.02), 0.001, [&](const Vector3d& p) {
    double d = std::numeric_limits<double>::infinity();
    for (const PlacedCapsule& c : scene.laryngoscope->capsules) {
      const Vector3d local = c.local_pose.inverse_apply(p);
      const double along = std::clamp(local.x(), -c.capsule.half_length_m, c.capsule.half_length_m);
      d = std::min(d, (local - Vector3d(along, 0, 0)).norm() - c.capsule.radius_m - thick);
    }
    return d;
  });
  sim::ShapeMaterial ett_material = blade_material;
  ett_material.channels = channel::ett;
  b.scene.shapes.blade_ett_sdf = b.builder.add_shape(grid, Pose::identity(), ett_material, frame);
}

// The walls' surfaces (body SDF, ETT wall, saliva shell) as the colliding particles meet them.
sim::ShapeMaterial tissue_wall_material(double h, std::uint32_t channels) {
  sim::ShapeMaterial material;
  material.margin_m = 0.25 * h;
  material.static_friction = 0.2;
  material.dynamic_friction = 0.1;
  material.channels = channels;
  return material;
}

// A grid around the tissue `carrier` holds of `field` (its value plus half a spacing: the surface moved inward), on
// the carrier's frame; -1 when that carrier holds no tissue.
template <typename Field>
std::int32_t add_carrier_sdf(SceneBuild& b, Carrier carrier, const sim::ShapeMaterial& material, Field field) {
  const std::vector<Vector3d> region = b.tissue_carried_by(carrier);
  if (region.empty()) return -1;
  const double inward_offset = 0.5 * b.h;
  const auto grid =
      sample_grid(bounds_of(region, 3.0 * b.h), 1.1 * b.h, [&](const Vector3d& p) { return field(p) + inward_offset; });
  return b.builder.add_shape(grid, Pose::identity(), material, b.frame_of(carrier));
}

// The body SDF moved inward (seed 5.5), one per rigid carrier so it follows the skeleton: each holds the tissue whose
// nearest bone is its carrier. The ETT's walls: only the tissue that is pinned (the outer layer of each wall, and
// tissue on bone) is rigid for the tube; the free tissue inside it meets the tube particle to particle and gives way
// as tissue does (and as the blade lifts it). The surface runs through the pinned particles' centres.
void add_body_shapes(SceneBuild& b) {
  const detail::AnatomyLayout& layout = b.layout;
  ShapeIndices& shapes = b.scene.shapes;
  const sim::ShapeMaterial body_material = tissue_wall_material(b.h, channel::body_sdf);
  const auto body_sdf = [&](Carrier carrier) {
    return add_carrier_sdf(b, carrier, body_material,
                           [&](const Vector3d& p) { return detail::carrier_tissue(layout, carrier, p); });
  };
  shapes.body_sdf_head = body_sdf(Carrier::head);
  shapes.body_sdf_neck = body_sdf(Carrier::table);
  shapes.body_sdf_mandible = body_sdf(Carrier::mandible);
  if (!b.scene.ett) return;
  sim::ShapeMaterial wall_material = body_material;
  wall_material.channels = channel::ett_wall;
  const auto ett_wall_sdf = [&](Carrier carrier) {
    return add_carrier_sdf(b, carrier, wall_material, [&](const Vector3d& p) {
      return detail::ett_wall(layout, carrier, p, kPinnedWallLayers * b.h, kBoneReach * b.h);
    });
  };
  shapes.ett_wall_sdf_head = ett_wall_sdf(Carrier::head);
  shapes.ett_wall_sdf_neck = ett_wall_sdf(Carrier::table);
  shapes.ett_wall_sdf_mandible = ett_wall_sdf(Carrier::mandible);
}

void add_suction_shape(SceneBuild& b) {
  const SuctionGeometry& suction = *b.scene.suction;
  sim::ShapeMaterial suction_material;
  suction_material.margin_m = 0.25 * b.h;
  suction_material.channels = channel::suction;
  geometry::Capsule catheter{0.5 * suction.outer_diameter_m, 0.5 * suction.length_m};
  Pose local;
  local.position = Vector3d(0.5 * suction.length_m, 0, 0);
  b.scene.shapes.suction_capsule = b.builder.add_shape(catheter, local, suction_material, b.scene.frames.suction);
}

// The saliva's glands and pools, and its shell: negative between the lumen's surface and 10 mm outside it, so saliva
// pressed into a thin wall is pushed back into the lumen (the nearer boundary until 5 mm deep), never out of the body.
// One per carrier, each where that carrier's bone is the nearest, on its frame, like the body SDF: a single shell on
// the table frame stood, once the head rose, across the head's lumen, and the saliva squeezed between it and the
// head's walls was shot out of the mouth (108 of 200 particles in 5 s on term-default at 8 x 2).
void add_saliva_and_shell(SceneBuild& b) {
  const detail::AnatomyLayout& layout = b.layout;
  b.scene.saliva.rate_per_s = 40.0;
  b.scene.saliva.pool_per_gland = 400;
  detail::add_saliva(b.scene, b.builder);
  geometry::Aabb shell_box = detail::tissue_bounds(layout);
  shell_box.max.x() = std::min(shell_box.max.x(), layout.oropharynx.x());
  const double shell_m = 0.010;
  const sim::ShapeMaterial shell_material = tissue_wall_material(b.h, channel::lumen_shell);
  const auto add_shell = [&](Carrier carrier) {
    const auto shell = sample_grid(shell_box, kLumenShellGridSpacing_m, [&](const Vector3d& p) {
      const double d = layout.lumen(p);
      return std::max({-d, d - shell_m, detail::carrier_region(layout, carrier, p)});
    });
    return b.builder.add_shape(shell, Pose::identity(), shell_material, b.frame_of(carrier));
  };
  b.scene.shapes.lumen_shell_sdf = add_shell(Carrier::table);
  b.scene.shapes.lumen_shell_sdf_head = add_shell(Carrier::head);
}

// Controls: the scene's ranges within the joints' physical ranges (seed 5.4.1).
void set_controls(AirwayScene& scene) {
  const schema::SceneDescription& description = scene.description;
  scene.limits.head_elevation = limit(description.head_elevation, 0.0, 30.0);
  scene.limits.jaw_opening = limit(description.jaw_opening, 0.0, 35.0 * description.difficulty.jaw_opening_scale);
  scene.limits.table_angle = limit(description.table_angle, -45.0, 45.0);
  scene.initial_controls = clamp_controls(
      scene, {description.head_elevation.initial_deg * kDegree, description.jaw_opening.initial_deg * kDegree,
              description.table_angle.initial_deg * kDegree});
}
}  // namespace

AirwayScene build_airway_scene(const schema::SceneDescription& description, const SceneBuildOptions& options) {
  AirwayScene scene;
  scene.description = description;
  const AnatomyParameters parameters = scene_anatomy_parameters(description, options);
  scene.anatomy = scene_anatomy(description, parameters);
  const double h = parameters.particle_spacing_m;
  sim::ModelBuilder builder;
  configure_solver(description, h, builder.settings());
  SceneBuild build{scene, builder, *scene.anatomy.layout, h, kTissueDensity_kg_per_m3 * h * h * h};

  add_frames(build);
  add_particles(build);
  detail::add_soft_body_clusters(scene, builder);
  detail::add_tongue_and_epiglottis_springs(scene, builder);
  if (scene.ett) detail::add_ett(scene, builder);  // a tube of rings of three particles, springs from E and I
  if (scene.laryngoscope) add_blade_shapes(build);
  add_body_shapes(build);
  if (scene.suction) add_suction_shape(build);
  if (description.difficulty.saliva) add_saliva_and_shell(build);

  scene.model = builder.build();
  scene.frames.count = static_cast<std::int32_t>(scene.model.initial_frame_poses.size());
  set_controls(scene);
  detail::add_render_meshes(scene);
  return scene;
}
}  // namespace eti::airway
