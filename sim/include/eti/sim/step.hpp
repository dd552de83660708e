#pragma once
// Advancing time: step() is the only function that changes a State's physical part.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "eti/common/worker_team.hpp"
#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"

namespace eti::sim {
/// Revision of the simulation's arithmetic (step(), the rigid layer whose proxy a recording feeds to it, and the
/// haptic force the recording logs): raised whenever a change alters any result bit of some model (an order of
/// summation, a fit, a contact, the rigid layer's collision world being rebuilt from its state every frame, a sign of
/// the haptic coupling). Logs carry it inside their model fingerprint, so a log recorded by another revision is
/// refused by replay verification with that reason instead of failing at its first frame; git log of this line says
/// what each revision changed.
inline constexpr std::uint64_t solver_revision = 15;

/// What the outside world sets for one frame.
struct StepInputs {
  /// Target pose of every kinematic frame at the end of this frame (empty: frames keep their poses). Frames move
  /// by linear/spherical interpolation across the substeps, and shapes on them move with them.
  std::vector<Pose> frame_poses;
  /// Fluid removal (suction): at the start of the frame every active fluid particle within radius_m of centre_m
  /// (|x - c| <= r) becomes inactive; emitter particles go back to their pool, others are gone for good.
  struct RemovalSphere {
    Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
    double radius_m = 0.0;
  };
  std::vector<RemovalSphere> fluid_removals;
};

/// How to run (never what is computed: results are bit-identical for every thread count).
/// How the bending rows run: the widest kernel the CPU has (4 rows side by side with AVX2, else 2), or a chosen one
/// (tests and benchmarks). Every kernel gives the same bits; lanes4 on a CPU without AVX2 is an eti::Error.
enum class BendingKernel : std::uint8_t { widest, scalar, lanes2, lanes4 };

struct ExecutionOptions {
  int threads = 1;                         // 0: the cores free when the step starts (eti::free_cores)
  bool compute_residuals = true;           // fill State::residuals after the step
  std::int64_t min_parallel_items = 1024;  // shorter loops run on the calling thread
  BendingKernel bending_kernel = BendingKernel::widest;
  // When loops stay on the calling thread (a busy machine, sharing that does not pay); tests of thread-count
  // invariance use WorkerTeamPolicy::always_share().
  eti::WorkerTeamPolicy team_policy;
};

/// Advances `state` by one frame (settings.frame_dt_s, in settings.substeps substeps of settings.iterations
/// iterations). Returns the state's status: when the solver meets a non-finite value, an exploding speed or a
/// degenerate/inverted cluster it stops, sets State::status and State::failure, and leaves the positions of the last
/// good substep; a failed state is not stepped again. Throws eti::Error for inputs that do not fit the model.
SolverStatus step(const Model& model, State& state, const StepInputs& inputs = {},
                  const ExecutionOptions& options = {});
}  // namespace eti::sim
