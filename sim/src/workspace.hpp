#pragma once
// The solver's scratch memory, sized from what the Model declares (a phase the model lacks allocates nothing).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "eti/geometry/aabb.hpp"
#include "eti/sim/model.hpp"
#include "gauss_seidel.hpp"
#include "spatial_hash.hpp"

namespace eti::sim::detail {
/// A contact between a particle and a shape, made at detection and solved as a half-space each iteration.
struct ShapeContactSlot {
  std::int32_t shape = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  Eigen::Vector3d shape_displacement = Eigen::Vector3d::Zero();  // motion of the contact point over the substep
  double depth_m = 0.0;
  double normal_correction_m = 0.0;  // accumulated over the iterations
};

/// Where a cluster's fit puts its members: goal = rotation (rest offset - rest_shift) + centre (rest_shift: the
/// kinematic members' mean rest offset for a held cluster, else 0). Kept per cluster, not per member, so the blend
/// recomputes each goal from read-only rest data instead of reading goals another thread wrote.
struct ClusterGoalFrame {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d rest_shift = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal(const Eigen::Vector3d& rest_offset) const {
    return rotation * (rest_offset - rest_shift) + centre;
  }
};

struct Workspace {
  const Model* prepared_for = nullptr;
  bool lists_stale = true;  // particle activity changed since the active lists were built

  std::vector<Eigen::Vector3d> predicted;       // p: the positions being projected
  std::vector<Pose> frame_start;                // kinematic frames at the start of the frame
  std::vector<Pose> substep_begin_frames;       // ... at the start of the current substep
  std::vector<Pose> substep_end_frames;         // ... at its end
  std::vector<std::int32_t> frame_of_particle;  // per kinematic binding, resolved
  GaussSeidelPlan gauss_seidel;                 // distances, particle attachments, bendings

  // Shapes (only when the model has shapes).
  std::vector<Pose> shape_begin_poses;
  std::vector<Pose> shape_end_poses;
  std::vector<eti::geometry::Aabb> shape_boxes;
  std::vector<double> shape_motion_bounds_m;    // per shape: how far any point of its box moves in the substep
  double largest_shape_motion_m = 0.0;          // the largest of them
  std::vector<ShapeContactSlot> contact_slots;  // max_shape_contacts_per_particle per particle
  std::vector<std::uint8_t> contact_counts;
  std::vector<std::int32_t> contacted_particles;  // those with a shape contact this substep, ascending
  /// The shapes a particle's channels meet (ascending), one list per distinct channel set, and each particle's list
  /// (no_shapes: none): detection visits those instead of testing every shape's channels per particle.
  static constexpr std::uint16_t no_shapes = 0xffff;
  std::vector<std::vector<std::int32_t>> shape_lists;
  std::vector<std::uint16_t> particle_shape_lists;

  // Particle neighbours (only with particle collisions or fluid).
  std::vector<std::int32_t> hashed_particles;     // active particles in some hash below (the union)
  std::vector<std::int32_t> colliding_particles;  // contact rows: active, dynamic, with a partner class (ascending)
  std::vector<std::vector<std::int32_t>> class_members;  // per collision class: its active particles (ascending)
  std::vector<SpatialHash> class_hashes;                 // per collision class, cells of the contact reach
  SpatialHash hash;                                      // the active fluid particles, cells of the fluid reach
  struct HashBuild {
    SpatialHash* hash;
    const std::vector<std::int32_t>* members;
    double cell_m;
  };
  std::vector<HashBuild> hash_builds;  // this substep's (scratch of find_particle_neighbours)
  NeighbourLists contact_neighbours;   // one row per colliding particle
  // Each pair of distinct classes is searched from one side only, the class with fewer particles in the model (the
  // tube's rows look for tissue; the tissue's rows do not look for the tube), and the pairs found are mirrored into
  // the other side's rows. Per entry of model.collision_classes.partners: 1 when the row's class searches that
  // partner (a class searches itself). Per class: whether some class searches its hash.
  std::vector<std::uint8_t> partner_searched;
  std::vector<std::uint8_t> class_searched;
  std::vector<std::int32_t> search_particles;         // active members of classes that search a partner (pinned too)
  NeighbourLists search_neighbours;                   // one row per search particle
  std::vector<std::int32_t> contact_row_of_particle;  // row in colliding_particles, or -1
  std::vector<std::int32_t> own_counts, mirrored_counts, row_fill;  // scratch for joining the two
  NeighbourLists fluid_neighbours;                                  // one row per fluid particle
  /// Contact rows with at least one neighbour this substep, ascending: a few hundred of the scene's 7,000 rows, and
  /// the only ones a projection can move.
  std::vector<std::int32_t> touching_rows;
  std::vector<Eigen::Vector3d> deltas;  // per touching row

  // Clusters (only with clusters).
  std::vector<ClusterGoalFrame> cluster_goal_frames;
  std::vector<std::uint8_t> cluster_status;  // SolverStatus per cluster for the last projection
  /// Particles in a cluster that can move (inverse mass > 0): pinned ones never do, and left in the list they made
  /// the static halves of the blend loop unequal (the ETI tissue's pinned particles are numbered last).
  std::vector<std::int32_t> clustered_particles;
  /// The blend rows split between `blend_split_threads` threads at equal membership counts (the tongue's particles,
  /// numbered together, are in more clusters each).
  std::vector<std::int64_t> blend_splits;
  int blend_split_threads = 0;
  /// The blend's view of the memberships, in the order it visits them (ClusterSet::particle_slots: a particle's
  /// slots side by side), so a row reads three runs instead of three scattered slots: cluster and rest offset per
  /// entry, copied from the model at preparation.
  std::vector<std::int32_t> blend_clusters;
  std::vector<Eigen::Vector3d> blend_rest_offsets_m;
  std::vector<Eigen::Vector3d> cluster_lambdas;  // XPBD clusters: per blend entry, zeroed by each substep's first blend

  // Fluid (only with fluid).
  std::vector<double> fluid_densities;
  std::vector<double> fluid_lambdas;
  std::vector<Eigen::Vector3d> fluid_velocities;
  std::vector<Eigen::Vector3d> fluid_vorticities;
  std::vector<Eigen::Vector3d> deltas_fluid;
  std::vector<std::int32_t> fluid_rows;             // the active fluid particles (ascending): one row each
  std::vector<std::int32_t> fluid_row_of_particle;  // -1 for non-fluid or inactive particles
  // Per fluid neighbour pair (like fluid_neighbours.indices): the neighbour's row, and the spiky gradient and tensile
  // term of the last density pass.
  std::vector<std::int32_t> fluid_neighbour_rows;
  std::vector<Eigen::Vector3d> fluid_pair_gradients;
  std::vector<double> fluid_pair_tensile;
};
}  // namespace eti::sim::detail
