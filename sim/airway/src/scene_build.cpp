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
}  // namespace

AirwayScene build_airway_scene(const schema::SceneDescription& description, const SceneBuildOptions& options) {
  AirwayScene scene;
  scene.description = description;
  const PatientPreset preset = description.patient_preset == "preterm" ? PatientPreset::preterm : PatientPreset::term;
  if (description.patient_preset != "term" && description.patient_preset != "preterm")
    throw Error("scene: patient preset '" + description.patient_preset + "' is not term or preterm");
  AnatomyParameters parameters = anatomy_parameters(preset, description.difficulty.tongue_scale);
  parameters.particle_spacing_m = resolved_particle_spacing_m(description, options, parameters.particle_spacing_m);
  std::vector<PartReplacement> replacements;
  for (const schema::PatientMesh& mesh : description.patient_meshes) replacements.push_back(read_patient_mesh(mesh));
  scene.anatomy = build_anatomy(parameters, 0.0015 * parameters.layout_scale, std::move(replacements));
  apply_patient_landmarks(scene.anatomy.landmarks, description.patient_landmarks);
  check_patient_lumen(scene.anatomy);
  const detail::AnatomyLayout& layout = *scene.anatomy.layout;
  const double h = parameters.particle_spacing_m;
  const double particle_mass = kTissueDensity_kg_per_m3 * h * h * h;

  sim::ModelBuilder builder;
  sim::SolverSettings& settings = builder.settings();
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

  // Kinematic frames: the skeleton at rest (identity: the anatomy is built in the rest pose), then instruments.
  FrameIndices& frames = scene.frames;
  const auto add_frame = [&](const Pose& pose) {
    scene.rest_frame_poses.push_back(pose);
    return builder.add_frame(pose);
  };
  frames.table = add_frame(Pose::identity());
  frames.head = add_frame(Pose::identity());
  frames.mandible = add_frame(Pose::identity());
  const Landmarks& marks = scene.anatomy.landmarks;
  const Vector3d above_mouth = marks.mouth_entry_m - 0.06 * layout.oral_direction;
  const auto pointing = [&](const Vector3d& from, const Vector3d& along) {
    Pose pose;
    pose.position = from;
    pose.orientation = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitX(), along.normalized());
    return pose;
  };
  if (description.laryngoscope) {
    scene.laryngoscope = laryngoscope_geometry(blade_from_name(description.laryngoscope->blade));
    // Parked above the face, blade along the oral axis, well clear of the tissue.
    Pose parked = pointing(above_mouth - 0.05 * layout.oral_direction, layout.oral_direction);
    frames.laryngoscope = add_frame(parked);
  }
  if (description.ett) {
    scene.ett = ett_geometry(description.ett->inner_diameter_mm);
    // Parked 3 cm to the side of the laryngoscope's axis (on it, the thickened blade SDF shoved the tube at 5 m/s on
    // the first frame), the suction catheter is on the other side.
    frames.ett_connector = add_frame(pointing(
        above_mouth - scene.ett->length_m * layout.oral_direction - Vector3d(0.0, 0.03, 0.0), layout.oral_direction));
  }
  if (description.suction) {
    scene.suction = suction_geometry();
    frames.suction = add_frame(pointing(above_mouth - 0.04 * layout.oral_direction + Vector3d(0.0, 0.03, 0.0) -
                                            scene.suction->length_m * layout.oral_direction,
                                        layout.oral_direction));
  }
  const auto frame_of = [&](Carrier carrier) {
    return carrier == Carrier::head ? frames.head : (carrier == Carrier::mandible ? frames.mandible : frames.table);
  };

  // --- particles ---
  BodyRanges& bodies = scene.bodies;
  const auto range_from = [&](std::size_t first) {
    return ParticleRange{static_cast<std::int32_t>(first), static_cast<std::int32_t>(builder.particle_count() - first)};
  };
  const geometry::Aabb tissue_box = detail::tissue_bounds(layout);
  // Bones: the layer of lattice points within reach of the tissue (the rest of a bone touches nothing), kinematic on
  // their frames. Rigid by construction: no cluster needed.
  const auto add_bone = [&](Part part, Body body, ParticleRange& range) {
    const std::size_t first = builder.particle_count();
    const geometry::Aabb box = detail::part_box(layout, part);
    for (const Vector3d& p :
         lattice(box, h, [&](const Vector3d& q) { return layout.part(part, q) < 0.0 && layout.tissue(q) < 1.5 * h; })) {
      const std::int32_t id = builder.add_particle(p, particle_mass, phase_of(body));
      builder.bind_to_frame(id, frame_of(scene.anatomy.part(part).carrier));
    }
    range = range_from(first);
  };
  add_bone(Part::skull, Body::skull, bodies.skull);
  add_bone(Part::mandible, Body::mandible, bodies.mandible);
  add_bone(Part::neck, Body::neck, bodies.neck);

  // Tissue: the lattice points in the walls. Points near bone are pinned to that bone (seed 5.4.2), and so is the
  // outer layer of the wall, which the (not simulated) rest of the body holds. Pinned points farther than a cluster
  // radius from every free point would only form clusters that never move, so they are left out; pinned points
  // collide with nothing (the body SDF stands for the rigid wall).
  {
    const double bone_reach = kBoneReach * h;
    std::vector<Vector3d> free_points, pinned_points;
    std::vector<Carrier> pinned_carriers;
    for (const Vector3d& p : lattice(tissue_box, h, [&](const Vector3d& q) { return layout.tissue(q) < 0.0; })) {
      const double to_bone = std::min({layout.skull(p), layout.upper_gums(p), layout.mandible(p), layout.neck(p)});
      if (to_bone < bone_reach || layout.lumen(p) > detail::local_wall(layout, p) - kPinnedWallLayers * h) {
        pinned_points.push_back(p);
        pinned_carriers.push_back(layout.nearest_bone(p));
      } else {
        free_points.push_back(p);
      }
    }
    const double reach = detail::kTissueClusters.member_radius * h;
    const detail::PointGrid free_grid(free_points, reach);
    const std::size_t first = builder.particle_count();
    for (const Vector3d& p : free_points) builder.add_particle(p, particle_mass, phase_of(Body::tissue));
    Phase pinned_phase = phase_of(Body::tissue);
    pinned_phase.channels = 0;
    for (std::size_t i = 0; i < pinned_points.size(); ++i) {
      if (!free_grid.any_within(pinned_points[i], reach)) continue;
      const std::int32_t id = builder.add_particle(pinned_points[i], particle_mass, pinned_phase);
      builder.bind_to_frame(id, frame_of(pinned_carriers[i]));
      bodies.pinned_tissue.push_back(id);
    }
    bodies.tissue = range_from(first);
  }
  // Epiglottis: two layers of particles on the leaf's mid-surface (the leaf is thinner than the lattice), on a grid of
  // one spacing in the leaf's plane. A patient leaf is curved: its mid-surface is found along the normal through each
  // grid point (the middle of the first stretch inside its solid, searched in steps of a twentieth of a spacing).
  {
    const std::size_t first = builder.particle_count();
    const detail::EllipsoidSolid& leaf = layout.epiglottis;
    const bool patient_leaf = layout.replacement(Part::epiglottis) != nullptr;
    const int nu = static_cast<int>(std::floor(leaf.semi_axes_m.x() / h));
    const int nv = static_cast<int>(std::floor(leaf.semi_axes_m.y() / h));
    const auto mid_surface = [&](const Vector3d& in_plane) -> std::optional<double> {
      const double reach = leaf.semi_axes_m.z() + h, step = 0.05 * h;
      std::optional<double> entered;
      for (double t = -reach; t <= reach; t += step) {
        const bool inside = layout.epiglottis_solid(in_plane + t * leaf.axes.col(2)) < 0.0;
        if (inside && !entered) entered = t;
        if (!inside && entered) return 0.5 * (*entered + t - step);
      }
      return entered;
    };
    for (int layer = -1; layer <= 1; layer += 2)
      for (int i = -nu; i <= nu; ++i)
        for (int j = -nv; j <= nv; ++j) {
          const double u = i * h, v = j * h;
          Vector3d on_leaf = leaf.center_m + u * leaf.axes.col(0) + v * leaf.axes.col(1);
          if (patient_leaf) {
            const std::optional<double> middle = mid_surface(on_leaf);
            if (!middle) continue;
            on_leaf += *middle * leaf.axes.col(2);
          } else if ((u * u) / (leaf.semi_axes_m.x() * leaf.semi_axes_m.x()) +
                         (v * v) / (leaf.semi_axes_m.y() * leaf.semi_axes_m.y()) >
                     1.0) {
            continue;
          }
          builder.add_particle(on_leaf + layer * 0.35 * h * leaf.axes.col(2), particle_mass,
                               phase_of(Body::epiglottis));
        }
    bodies.epiglottis = range_from(first);
  }
  // Tongue: its own lattice.
  {
    const std::size_t first = builder.particle_count();
    const geometry::Aabb box = detail::part_box(layout, Part::tongue);
    for (const Vector3d& p : lattice(box, h, [&](const Vector3d& q) { return layout.tongue_solid(q) < 0.0; }))
      builder.add_particle(p, particle_mass, phase_of(Body::tongue));
    bodies.tongue = range_from(first);
  }
  if (bodies.tongue.count < 8 || bodies.tissue.count < 8 || bodies.epiglottis.count < 4)
    throw Error("scene: the anatomy is too small for the particle spacing");

  detail::add_soft_body_clusters(scene, builder);
  detail::add_tongue_and_epiglottis_springs(scene, builder);

  // --- the ETT: a tube of rings of three particles, axial springs from the real E and I ---
  if (scene.ett) detail::add_ett(scene, builder);

  // --- collision shapes ---
  ShapeIndices& shapes = scene.shapes;
  if (scene.laryngoscope) {
    sim::ShapeMaterial blade_material;
    blade_material.margin_m = 0.25 * h;
    blade_material.static_friction = 0.3;
    blade_material.dynamic_friction = 0.2;
    blade_material.channels = channel::soft;
    // Not swept: the blade stands at the proxy's last non-colliding pose (seed fig. 5.10), which jumps when the proxy
    // frees itself, and carrying tissue along such a jump is not what a blade does (swept, the calibrated expert
    // trial at 5 cm/s ended outside the airway: 660 swept contacts, relative paths up to 22 mm in one substep).
    blade_material.swept = false;
    for (const PlacedCapsule& capsule : scene.laryngoscope->capsules)
      shapes.blade_capsules.push_back(
          builder.add_shape(capsule.capsule, capsule.local_pose, blade_material, frames.laryngoscope));
    // The thicker blade for the ETT only (seed 5.5), sampled from the capsules.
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
    shapes.blade_ett_sdf = builder.add_shape(grid, Pose::identity(), ett_material, frames.laryngoscope);
  }
  // The body SDF moved inward (seed 5.5), one per rigid carrier so it follows the skeleton: each holds the tissue
  // whose nearest bone is its carrier.
  {
    sim::ShapeMaterial body_material;
    body_material.margin_m = 0.25 * h;
    body_material.static_friction = 0.2;
    body_material.dynamic_friction = 0.1;
    body_material.channels = channel::body_sdf;
    const double inward_offset = 0.5 * h;
    const double grid_spacing = 1.1 * h;
    const auto add_body_sdf = [&](Carrier carrier) {
      std::vector<Vector3d> region;
      for (std::int32_t i = bodies.tissue.first; i < bodies.tissue.end(); ++i) {
        const Vector3d& p = builder.position(i);
        if (layout.nearest_bone(p) == carrier) region.push_back(p);
      }
      if (region.empty()) return -1;
      const auto grid = sample_grid(bounds_of(region, 3.0 * h), grid_spacing, [&](const Vector3d& p) {
        return detail::carrier_tissue(layout, carrier, p) + inward_offset;
      });
      return builder.add_shape(grid, Pose::identity(), body_material, frame_of(carrier));
    };
    shapes.body_sdf_head = add_body_sdf(Carrier::head);
    shapes.body_sdf_neck = add_body_sdf(Carrier::table);
    shapes.body_sdf_mandible = add_body_sdf(Carrier::mandible);
    // The ETT's walls: only the tissue that is pinned (the outer layer of each wall, and tissue on bone) is rigid for
    // the tube; the free tissue inside it meets the tube particle to particle and gives way as tissue does (and as the
    // blade lifts it). The surface runs through the pinned particles' centres.
    body_material.channels = channel::ett_wall;
    const auto add_ett_wall_sdf = [&](Carrier carrier) {
      std::vector<Vector3d> region;
      for (std::int32_t i = bodies.tissue.first; i < bodies.tissue.end(); ++i) {
        const Vector3d& p = builder.position(i);
        if (layout.nearest_bone(p) == carrier) region.push_back(p);
      }
      if (region.empty()) return -1;
      const auto grid = sample_grid(bounds_of(region, 3.0 * h), grid_spacing, [&](const Vector3d& p) {
        return detail::ett_wall(layout, carrier, p, kPinnedWallLayers * h, kBoneReach * h) + inward_offset;
      });
      return builder.add_shape(grid, Pose::identity(), body_material, frame_of(carrier));
    };
    if (scene.ett) {
      shapes.ett_wall_sdf_head = add_ett_wall_sdf(Carrier::head);
      shapes.ett_wall_sdf_neck = add_ett_wall_sdf(Carrier::table);
      shapes.ett_wall_sdf_mandible = add_ett_wall_sdf(Carrier::mandible);
    }
  }
  if (scene.suction) {
    sim::ShapeMaterial suction_material;
    suction_material.margin_m = 0.25 * h;
    suction_material.channels = channel::suction;
    geometry::Capsule catheter{0.5 * scene.suction->outer_diameter_m, 0.5 * scene.suction->length_m};
    Pose local;
    local.position = Vector3d(0.5 * scene.suction->length_m, 0, 0);
    shapes.suction_capsule = builder.add_shape(catheter, local, suction_material, frames.suction);
  }
  if (description.difficulty.saliva) {
    scene.saliva.rate_per_s = 40.0;
    scene.saliva.pool_per_gland = 400;
    detail::add_saliva(scene, builder);
    // The shell: negative between the lumen's surface and 10 mm outside it, so saliva pressed into a thin wall is
    // pushed back into the lumen (the nearer boundary until 5 mm deep), never out of the body. One per carrier, each
    // where that carrier's bone is the nearest, on its frame, like the body SDF: a single shell on the table frame
    // stood, once the head rose, across the head's lumen, and the saliva squeezed between it and the head's walls was
    // shot out of the mouth (108 of 200 particles in 5 s on term-default at 8 x 2).
    geometry::Aabb shell_box = tissue_box;
    shell_box.max.x() = std::min(shell_box.max.x(), layout.oropharynx.x());
    const double shell_m = 0.010;
    sim::ShapeMaterial shell_material;
    shell_material.margin_m = 0.25 * h;
    shell_material.static_friction = 0.2;
    shell_material.dynamic_friction = 0.1;
    shell_material.channels = channel::lumen_shell;
    const auto add_shell = [&](Carrier carrier) {
      const auto shell = sample_grid(shell_box, kLumenShellGridSpacing_m, [&](const Vector3d& p) {
        const double d = layout.lumen(p);
        return std::max({-d, d - shell_m, detail::carrier_region(layout, carrier, p)});
      });
      return builder.add_shape(shell, Pose::identity(), shell_material, frame_of(carrier));
    };
    shapes.lumen_shell_sdf = add_shell(Carrier::table);
    shapes.lumen_shell_sdf_head = add_shell(Carrier::head);
  }

  scene.model = builder.build();
  scene.frames.count = static_cast<std::int32_t>(scene.model.initial_frame_poses.size());

  // Controls: the scene's ranges within the joints' physical ranges (seed 5.4.1).
  scene.limits.head_elevation = limit(description.head_elevation, 0.0, 30.0);
  scene.limits.jaw_opening = limit(description.jaw_opening, 0.0, 35.0 * description.difficulty.jaw_opening_scale);
  scene.limits.table_angle = limit(description.table_angle, -45.0, 45.0);
  scene.initial_controls = clamp_controls(
      scene, {description.head_elevation.initial_deg * kDegree, description.jaw_opening.initial_deg * kDegree,
              description.table_angle.initial_deg * kDegree});
  detail::add_render_meshes(scene);
  return scene;
}
}  // namespace eti::airway
