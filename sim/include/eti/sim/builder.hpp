#pragma once
// Declares a particle scene piece by piece and compiles it into an immutable Model. Every add_* returns the index
// of what it added in its list of the Model (and of State's multipliers/residuals). build() validates the whole
// scene and throws eti::Error with a one-line message naming the first problem.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "eti/sim/model.hpp"

namespace eti::sim {
class ModelBuilder {
 public:
  SolverSettings& settings() { return model_.settings; }

  /// mass_kg > 0 for a dynamic particle; 0 pins it (zero inverse mass, it never moves).
  std::int32_t add_particle(const Eigen::Vector3d& position_m, double mass_kg, const Phase& phase = {},
                            const Eigen::Vector3d& velocity_m_per_s = Eigen::Vector3d::Zero());
  /// Marks a particle pinned (zero inverse mass) while keeping its mass for cluster weighting.
  void pin(std::int32_t particle);

  /// Rest length from the current particle positions. `compress` defaults to `stretch`.
  std::int32_t add_distance(std::int32_t a, std::int32_t b, Stiffness stretch);
  std::int32_t add_distance(std::int32_t a, std::int32_t b, Stiffness stretch, Stiffness compress,
                            double rest_length_m = -1.0);
  /// Rest angle from the current positions (see BendingConstraint for the vertex roles).
  std::int32_t add_bending(std::int32_t wing_a, std::int32_t wing_b, std::int32_t edge_a, std::int32_t edge_b,
                           Stiffness stiffness);
  /// Spring between particles of two objects (e.g. tongue to mouth, seed 5.4.2); rest length from positions.
  std::int32_t add_particle_attachment(std::int32_t a, std::int32_t b, Stiffness stiffness);

  /// A kinematic frame driven by StepInputs::frame_poses.
  std::int32_t add_frame(const Pose& initial_pose);
  /// Holds `particle` at its current position expressed in `frame` (the offset is fixed in the frame).
  std::int32_t add_frame_attachment(std::int32_t particle, std::int32_t frame, Stiffness stiffness);
  /// Makes `particle` kinematic: zero inverse mass, position = frame * (its current position in the frame).
  void bind_to_frame(std::int32_t particle, std::int32_t frame);

  /// A shape-matching cluster over `members` with stiffness alpha in [0, 1] (1 with one cluster: a rigid body).
  std::int32_t add_cluster(std::span<const std::int32_t> members, double stiffness);
  /// The same with a Stiffness: pbd(alpha) as above, or xpbd(compliance) in m/N: every member is held to its goal
  /// by a zero-length XPBD spring of that compliance (mass-split over the clusters holding it), so the cluster's
  /// stiffness does not depend on the iteration count or the time step.
  std::int32_t add_cluster(std::span<const std::int32_t> members, Stiffness stiffness);
  /// By default a cluster's kinematic (zero inverse mass) members weigh infinitely in its fit (ClusterSet::
  /// member_kinematic); this makes `cluster` weigh them by their mass like the others, so its fit may tilt away
  /// from them (the ETT's whole-tube cluster bends that way; see sim/airway add_ett).
  void weigh_kinematic_members_by_mass(std::int32_t cluster);

  /// A collision shape; `frame` -1 places it in the world (static), otherwise it moves with that frame.
  std::int32_t add_shape(const eti::geometry::ShapeGeometry& geometry, const Pose& local_pose,
                         const ShapeMaterial& material, std::int32_t frame = -1);

  void set_fluid(const FluidSettings& fluid) { model_.fluid = fluid; }

  /// Adds a fluid emitter with a pool of `pool_size` particles of `particle_mass_kg` and `phase` (which must carry
  /// phase_flags::fluid; set_fluid is required). The pool's particles are appended now (indices
  /// [pool_first_particle, + pool_size)); they may not be used by any constraint, cluster, attachment or binding.
  struct FluidEmitterSpec {
    std::int32_t frame = -1;
    Eigen::Vector3d local_point_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d local_direction = Eigen::Vector3d::UnitY();
    double cone_half_angle_rad = 0.0;
    double rate_per_s = 0.0;
    double min_speed_m_per_s = 0.0;
    double max_speed_m_per_s = 0.0;
    std::int32_t pool_size = 0;
    double particle_mass_kg = 0.0;
    Phase phase{0, phase_flags::fluid, all_channels};
  };
  /// Returns the emitter's index in Model::emitters (its pool: Model::emitters[e].first_particle, pool_size).
  std::int32_t add_fluid_emitter(const FluidEmitterSpec& spec);
  const FluidEmitter& emitter(std::int32_t index) const;

  std::size_t particle_count() const { return model_.rest_positions_m.size(); }
  const Eigen::Vector3d& position(std::int32_t particle) const;

  /// Validates and compiles. The builder can be used again afterwards.
  Model build() const;

 private:
  void check_particle(std::int32_t particle, const char* what) const;
  Model model_;
  std::vector<std::vector<std::int32_t>> cluster_members_;
  std::vector<double> cluster_stiffness_;
  std::vector<double> cluster_compliance_;           // -1: PBD alpha
  std::vector<std::uint8_t> cluster_mass_weighted_;  // 1: kinematic members weigh by mass in the fit
};

/// Generates a rectangular cloth of nx x ny particles in the x-z plane at height y0 (helpers for tests, benches and
/// scenes). Adds structural and shear distance constraints on the triangle edges and a bending constraint on every
/// interior edge; returns the particle index of grid node (i, j) as first + j * nx + i.
struct ClothSpec {
  int nx = 2;
  int ny = 2;
  double spacing_m = 0.01;
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();
  double particle_mass_kg = 1e-3;
  Stiffness stretch = Stiffness::rigid();
  Stiffness bending = Stiffness::xpbd(1.0);
  Phase phase;
};
struct ClothIndices {
  std::int32_t first_particle = 0;
  std::int32_t first_distance = 0;
  std::int32_t distance_count = 0;
  std::int32_t first_bending = 0;
  std::int32_t bending_count = 0;
};
ClothIndices add_cloth(ModelBuilder& builder, const ClothSpec& spec);
}  // namespace eti::sim
