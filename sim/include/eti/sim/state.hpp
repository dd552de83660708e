#pragma once
// Everything about a running scene that changes with time. The physical part (hashed by state_hash) is what
// determines the future; the outputs of the last step (contacts, residuals, timing) and the solver's scratch memory
// are carried along but never hashed.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "eti/sim/model.hpp"

namespace eti::sim {
enum class SolverStatus : std::uint8_t { ok, non_finite, exploding, degenerate_cluster, inverted_cluster };
const char* status_name(SolverStatus status);

/// A particle touching (or within the margin of) a collision shape during the last substep of a frame.
struct Contact {
  std::int32_t particle = -1;
  std::int32_t shape = -1;
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();  // closest surface point, world frame
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();   // outward unit normal of the shape
  double depth_m = 0.0;         // penetration of the particle's sphere at detection (> 0 overlapping)
  double normal_force_N = 0.0;  // m * (normal position correction) / h^2 over the substep
};

/// Constraint errors C measured at the end of the last step, in the constraints' order in the Model.
struct Residuals {
  std::vector<double> distance_m;  // |p_a - p_b| - rest
  std::vector<double> attachment_m;
  std::vector<double> bending_rad;
  std::vector<double> frame_attachment_m;
  std::vector<double> cluster_max_goal_distance_m;  // per cluster: max |g_i - p_i| over its members
  double fluid_mean_density_ratio = 0.0;            // mean rho_i / rho_0 over fluid particles
  double fluid_max_compression = 0.0;               // max(rho_i / rho_0 - 1, 0)
};

/// Wall time of the last step's phases (not deterministic, never hashed).
struct StepTiming {
  double total_ms = 0.0;
  double collision_detection_ms = 0.0;
  double constraints_ms = 0.0;
  double velocity_update_ms = 0.0;
};

/// What an emitter has done since time 0 (hashed).
struct EmitterCounters {
  std::uint64_t requested = 0;  // floor(rate * t): what the rate asked for
  std::uint64_t emitted = 0;    // requests that found a free slot
  std::uint64_t dropped = 0;    // requests refused because the pool was full (requested = emitted + dropped)
  std::uint64_t removed = 0;    // particles returned to the pool by StepInputs::fluid_removals
  std::int32_t active = 0;      // pool particles currently active (emitted - removed)
};

namespace detail {
struct Workspace;
/// Owns the solver's scratch buffers. Copying a State gives the copy fresh (empty) scratch, so copies never share
/// memory and can be stepped independently.
class ScratchHandle {
 public:
  ScratchHandle();
  ~ScratchHandle();
  ScratchHandle(const ScratchHandle&);
  ScratchHandle& operator=(const ScratchHandle&);
  ScratchHandle(ScratchHandle&&) noexcept;
  ScratchHandle& operator=(ScratchHandle&&) noexcept;
  Workspace& get();

 private:
  std::unique_ptr<Workspace> workspace_;
};
}  // namespace detail

struct State {
  // --- physical state (hashed) ---
  double time_s = 0.0;
  std::uint64_t frame = 0;
  std::vector<Eigen::Vector3d> positions_m;
  std::vector<Eigen::Vector3d> velocities_m_per_s;
  std::vector<Pose> frame_poses;                      // kinematic frames at the end of the last frame
  std::vector<Eigen::Quaterniond> cluster_rotations;  // last extracted rotation per cluster (warm start)
  /// XPBD multipliers accumulated over the last substep, per constraint in Model order; lambda / h^2 is the force
  /// (N for distances and attachments, N m for bending).
  std::vector<double> distance_lambdas;
  std::vector<double> attachment_lambdas;
  std::vector<double> bending_lambdas;
  std::vector<double> frame_attachment_lambdas;
  std::uint64_t rng_state = 0;
  /// 1 for a particle taking part in the simulation, 0 for an emitter pool slot that is free (or a fluid particle
  /// removed for good). Inactive particles keep their parked position and zero velocity.
  std::vector<std::uint8_t> particle_active;
  std::vector<EmitterCounters> emitter_counters;  // per Model::emitters
  std::uint64_t removed_fluid_particles = 0;      // all removals, pool or not
  SolverStatus status = SolverStatus::ok;
  std::string failure;  // one line naming what failed (empty while ok)

  // --- outputs of the last step (not hashed) ---
  std::vector<Contact> contacts;
  Residuals residuals;
  StepTiming timing;
  double last_substep_dt_s = 0.0;
  /// Neighbour rows that hit SolverSettings::max_particle_neighbours or max_fluid_neighbours in the last step, summed
  /// over its substeps: 0 in ordinary scenes; nonzero means some contacts or fluid neighbours were left out.
  std::uint64_t neighbour_capped_rows = 0;

  // --- solver scratch (not hashed, not copied) ---
  detail::ScratchHandle scratch;

  bool ok() const { return status == SolverStatus::ok; }
  bool active(std::int32_t particle) const { return particle_active[static_cast<std::size_t>(particle)] != 0; }
};

/// The state at time 0: rest positions, initial velocities, initial frame poses, zero multipliers.
State initial_state(const Model& model);

/// 64-bit hash of the physical state (exact bits of every double), for the recorder to log each frame and for
/// determinism checks. Equal states hash equal; any changed bit changes it with overwhelming probability.
std::uint64_t state_hash(const State& state);
}  // namespace eti::sim
