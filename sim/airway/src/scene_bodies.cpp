// Soft bodies of the scene: clusters, tongue and epiglottis springs, and the ETT tube.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "anatomy_layout.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "scene_parts.hpp"

namespace eti::airway::detail {
using Eigen::Vector3d;

namespace {
std::vector<Vector3d> positions(const sim::ModelBuilder& builder, std::int32_t first, std::int32_t count) {
  std::vector<Vector3d> out;
  out.reserve(static_cast<std::size_t>(count));
  for (std::int32_t i = first; i < first + count; ++i) out.push_back(builder.position(i));
  return out;
}

// True when the straight segment a-b crosses the open airway (so the two points are not joined by tissue).
bool crosses_lumen(const AnatomyLayout& layout, const Vector3d& a, const Vector3d& b) {
  for (int k = 1; k < 8; ++k)
    if (layout.lumen(a + (k / 8.0) * (b - a)) < 0.0) return true;
  return false;
}

// Closest particle of [first, first + count) to p within max_distance, or -1.
std::int32_t closest(const sim::ModelBuilder& builder, std::int32_t first, std::int32_t count, const Vector3d& p,
                     double max_distance) {
  std::int32_t best = -1;
  double best_d2 = max_distance * max_distance;
  for (std::int32_t i = first; i < first + count; ++i) {
    const double d2 = (builder.position(i) - p).squaredNorm();
    if (d2 <= best_d2) {
      best_d2 = d2;
      best = i;
    }
  }
  return best;
}
}  // namespace

void add_soft_body_clusters(AirwayScene& scene, sim::ModelBuilder& builder) {
  const AnatomyLayout& layout = *scene.anatomy.layout;
  const double h = scene.anatomy.parameters.particle_spacing_m;
  BodyRanges& bodies = scene.bodies;
  // Tissue and epiglottis particles are consecutive: one cluster generation over both (seed 5.4.2).
  if (bodies.epiglottis.first != bodies.tissue.end()) throw Error("scene: tissue and epiglottis are not consecutive");
  const std::int32_t first = bodies.tissue.first;
  const std::int32_t count = bodies.tissue.count + bodies.epiglottis.count;
  const std::vector<Vector3d> rest = positions(builder, first, count);
  geometry::ClusterOptions options;
  options.seed_spacing_m = kTissueClusters.seed_spacing * h;
  options.member_radius_m = kTissueClusters.member_radius * h;
  options.shuffle_seed = static_cast<std::uint64_t>(scene.description.seed);
  const std::vector<geometry::Cluster> clusters = geometry::generate_clusters(rest, options);
  const auto is_epiglottis = [&](std::int32_t local) { return bodies.epiglottis.contains(first + local); };
  std::int32_t added = 0;
  std::int32_t first_cluster = -1;
  for (const geometry::Cluster& cluster : clusters) {
    std::vector<std::int32_t> members;
    const bool epiglottis_seed = is_epiglottis(cluster.seed_particle);
    const Vector3d& seed_position = rest[static_cast<std::size_t>(cluster.seed_particle)];
    for (const std::int32_t local : cluster.members) {
      // Wrong assignments (seed fig. 5.7): an epiglottis particle in a tissue cluster across the airway, or a tissue
      // particle in an epiglottis cluster across it, would tie the leaf to tissue it does not touch.
      const bool mixed = is_epiglottis(local) != epiglottis_seed;
      if (mixed && crosses_lumen(layout, rest[static_cast<std::size_t>(local)], seed_position)) continue;
      members.push_back(first + local);
    }
    if (members.size() < 4) continue;
    const std::int32_t id = builder.add_cluster(members, kTissueClusters.stiffness);
    if (first_cluster < 0) first_cluster = id;
    ++added;
  }
  bodies.tissue_clusters = {first_cluster, added};
  // The epiglottis' extra cluster over all its particles.
  {
    std::vector<std::int32_t> members(static_cast<std::size_t>(bodies.epiglottis.count));
    for (std::int32_t i = 0; i < bodies.epiglottis.count; ++i)
      members[static_cast<std::size_t>(i)] = bodies.epiglottis.first + i;
    const double stiffness =
        std::clamp(kEpiglottisClusterStiffness * scene.description.difficulty.epiglottis_stiffness_scale, 0.01, 1.0);
    bodies.epiglottis_cluster = {builder.add_cluster(members, stiffness), 1};
  }
  // Tongue clusters: its own spacing and stiffness.
  {
    const std::vector<Vector3d> tongue_rest = positions(builder, bodies.tongue.first, bodies.tongue.count);
    geometry::ClusterOptions tongue_options;
    tongue_options.seed_spacing_m = kTongueClusters.seed_spacing * h;
    tongue_options.member_radius_m = kTongueClusters.member_radius * h;
    tongue_options.shuffle_seed = static_cast<std::uint64_t>(scene.description.seed) + 1;
    std::int32_t tongue_first = -1, tongue_added = 0;
    for (const geometry::Cluster& cluster : geometry::generate_clusters(tongue_rest, tongue_options)) {
      if (cluster.members.size() < 4) continue;
      std::vector<std::int32_t> members;
      for (const std::int32_t local : cluster.members) members.push_back(bodies.tongue.first + local);
      const std::int32_t id = builder.add_cluster(members, kTongueClusters.stiffness);
      if (tongue_first < 0) tongue_first = id;
      ++tongue_added;
    }
    bodies.tongue_clusters = {tongue_first, tongue_added};
  }
}

void add_tongue_and_epiglottis_springs(AirwayScene& scene, sim::ModelBuilder& builder) {
  const AnatomyLayout& layout = *scene.anatomy.layout;
  const double h = scene.anatomy.parameters.particle_spacing_m;
  BodyRanges& bodies = scene.bodies;
  const sim::Stiffness spring = sim::Stiffness::xpbd(1e-4);  // 10 kN/m per spring
  // Tongue underside (the half toward the mouth floor, within two spacings of the surface) to the closest tissue
  // particle within the threshold (seed 5.4.2, fig. 5.8).
  const double threshold = 4.0 * h;
  const EllipsoidSolid& tongue = layout.tongue;
  // The floor side of the tongue: deeper than 30 % of its half thickness above its middle, measured toward the mouth
  // floor. The procedural tongue's third axis is that direction; a patient tongue's extent is taken along the oral
  // axes' caudal direction (oral_caudal, the same direction).
  const bool patient_tongue = layout.replacement(Part::tongue) != nullptr;
  double middle = 0.0, half_thickness = tongue.semi_axes_m.z();
  if (patient_tongue) {
    double low = std::numeric_limits<double>::infinity(), high = -low;
    for (std::int32_t i = bodies.tongue.first; i < bodies.tongue.end(); ++i) {
      const double depth = layout.oral_caudal.dot(builder.position(i));
      low = std::min(low, depth);
      high = std::max(high, depth);
    }
    middle = 0.5 * (low + high);
    half_thickness = 0.5 * (high - low);
  }
  for (std::int32_t i = bodies.tongue.first; i < bodies.tongue.end(); ++i) {
    const Vector3d& p = builder.position(i);
    const double depth =
        patient_tongue ? layout.oral_caudal.dot(p) - middle : (tongue.axes.transpose() * (p - tongue.center_m)).z();
    if (depth < -0.3 * half_thickness || layout.tongue_solid(p) < -2.0 * h) continue;
    const std::int32_t mouth = closest(builder, bodies.tissue.first, bodies.tissue.count, p, threshold);
    if (mouth >= 0) bodies.tongue_attachments.push_back(builder.add_particle_attachment(i, mouth, spring));
  }
  if (bodies.tongue_attachments.empty()) throw Error("scene: the tongue found no mouth floor to attach to");
  // Epiglottis base (its first 1.5 spacings) to the tissue beneath it.
  const EllipsoidSolid& leaf = layout.epiglottis;
  int base_springs = 0;
  for (std::int32_t i = bodies.epiglottis.first; i < bodies.epiglottis.end(); ++i) {
    const Vector3d& p = builder.position(i);
    const double along = leaf.axes.col(0).dot(p - leaf.center_m);
    if (along > -leaf.semi_axes_m.x() + 1.5 * h) continue;
    const std::int32_t tissue = closest(builder, bodies.tissue.first, bodies.tissue.count, p, threshold);
    if (tissue >= 0) {
      builder.add_particle_attachment(i, tissue, sim::Stiffness::xpbd(1e-4));
      ++base_springs;
    }
  }
  if (base_springs == 0) throw Error("scene: the epiglottis base found no tissue to attach to");
}

void add_ett(AirwayScene& scene, sim::ModelBuilder& builder) {
  const EttGeometry& ett = *scene.ett;
  // Rings of three particles at radius a with A a^2 / 2 = I, so axial springs k = E A / (3 l) give the tube's real
  // bending stiffness E I (and its axial stiffness E A).
  const double area =
      M_PI * 0.25 * (ett.outer_diameter_m * ett.outer_diameter_m - ett.inner_diameter_m * ett.inner_diameter_m);
  const double ring_radius = std::sqrt(2.0 * ett.second_moment_m4 / area);
  const double l = ett.particle_spacing_m;
  const int rings = static_cast<int>(std::round(ett.length_m / l)) + 1;
  const double particle_mass = ett.mass_per_length_kg_per_m * l / 3.0;
  const double axial_compliance = 3.0 * l / (ett.youngs_modulus_Pa * area);
  const sim::Phase phase = [] {
    sim::Phase p;
    p.group = static_cast<std::int32_t>(Body::ett);
    p.channels = channel::ett | channel::ett_wall | channel::particles;
    return p;
  }();
  const std::int32_t frame = scene.frames.ett_connector;
  // The frame's initial pose (recorded by build_airway_scene as it added the frames) places the tube.
  const Pose pose = scene.rest_frame_poses.at(static_cast<std::size_t>(frame));
  const std::size_t first = builder.particle_count();
  for (int r = 0; r < rings; ++r)
    for (int k = 0; k < 3; ++k) {
      const double angle = 2.0 * M_PI * k / 3.0;
      const Vector3d local(r * l, ring_radius * std::cos(angle), ring_radius * std::sin(angle));
      // The hand-held connector rings weigh as the hand in the bending cluster's fit, which weighs its members by
      // mass (weigh_kinematic_members_by_mass below): with the tube's own mass the fitted tube pivoted about its
      // connector like a pendulum; weighed infinitely (the engine's default for kinematic members) the fit is the
      // connector's and the tube cannot bend at all (held horizontally its tip sags 0.6 mm, real tube 8.7 mm). The
      // finite weight lets the fit tilt with the sagging tube: that tilt is the tube's bending until the tube gets a
      // rod model.
      const bool connector = 3 * r < ett.connector_particles;
      builder.add_particle(pose.apply(local), connector ? kEttConnectorFitMassFactor * particle_mass : particle_mass,
                           phase);
    }
  const auto id = [&](int r, int k) { return static_cast<std::int32_t>(first) + 3 * r + (k % 3); };
  for (int r = 0; r < rings; ++r)
    for (int k = 0; k < 3; ++k) {
      builder.add_distance(id(r, k), id(r, k + 1), sim::Stiffness::rigid());  // ring: keeps the cross-section
      if (r + 1 < rings) {
        builder.add_distance(id(r, k), id(r + 1, k), sim::Stiffness::xpbd(axial_compliance));
        // Shear diagonals, softer so they add little bending stiffness (their axial share is (l/d)^2 / 5).
        builder.add_distance(id(r, k), id(r + 1, k + 1), sim::Stiffness::xpbd(5.0 * axial_compliance));
      }
    }
  // Bending: one shape-matching cluster over the whole tube, its members held to the tube's best rigid fit by
  // zero-length XPBD springs (compliance per member). Shape matching moves the whole tube to its fit in one pass, so
  // its stiffness no longer hangs on Gauss-Seidel converging along 60 segments (at 8 substeps x 2 iterations the
  // springs' tube hung like a rope: 117 mm tip sag held horizontally, real tube 8.7 mm). Overlapping windows of a few
  // rings were tried and were as soft: the engine blends overlapping clusters' goals Jacobi-style.
  std::vector<std::int32_t> members(static_cast<std::size_t>(3 * rings));
  for (int i = 0; i < 3 * rings; ++i) members[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(first) + i;
  const double bending_compliance = kEttBendingComplianceTimesEI_m2 / (ett.youngs_modulus_Pa * ett.second_moment_m4);
  scene.bodies.ett_clusters = {builder.add_cluster(members, sim::Stiffness::xpbd(bending_compliance)), 1};
  builder.weigh_kinematic_members_by_mass(scene.bodies.ett_clusters.first);
  for (int r = 0; r < ett.connector_particles / 3; ++r)
    for (int k = 0; k < 3; ++k) {
      builder.bind_to_frame(id(r, k), frame);
      scene.bodies.ett_connector.push_back(id(r, k));
    }
  scene.bodies.ett = {static_cast<std::int32_t>(first), 3 * rings};
}
}  // namespace eti::airway::detail
