#pragma once
// The phases of one substep, each in its own file. All are deterministic for any thread count.
#include <cstdint>
#include <string>

#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"
#include "eti/sim/step.hpp"
#include "parallel.hpp"
#include "workspace.hpp"

namespace eti::sim::detail {
struct SubstepContext {
  const Model& model;
  State& state;
  Workspace& ws;
  double h;  // substep length (s)
  Parallelism threads;
  BendingKernel bending_kernel;  // resolved: never widest
};

/// What a fluid row (a sweep over its 20-40 neighbours, or its search of 27 cells) costs in units of a cheap
/// per-particle loop item (Parallelism::heavier): the ETI scene's few hundred saliva rows ran on one thread.
constexpr std::int64_t kFluidRowWeight = 8;

/// A failure found inside a phase (status ok when none).
struct PhaseFailure {
  SolverStatus status = SolverStatus::ok;
  std::string message;
};

/// gauss_seidel.cpp: builds Workspace::gauss_seidel from the model; one iteration over distances, attachments and
/// bendings; zeroing and storing their multipliers (State's lists) around a substep.
void plan_gauss_seidel(const Model& model, Workspace& ws);
void project_gauss_seidel(SubstepContext& ctx);
/// The kernel a step runs its bending rows with: `requested`, or for widest the widest the CPU has (never widest).
/// Every kernel gives the same bits (bending_lanes.hpp); throws eti::Error for lanes4 on a CPU without AVX2.
BendingKernel resolve_bending_kernel(BendingKernel requested);
void reset_gauss_seidel_lambdas(Workspace& ws);
void store_gauss_seidel_lambdas(SubstepContext& ctx);
double wrap_angle(double angle);
/// atan2 within 2 ulp of libm (0 for (0, 0)), the same bits on every machine.
double fast_atan2(double y, double x);
void project_frame_attachments(SubstepContext& ctx);
void compute_constraint_residuals(const Model& model, State& state, const Parallelism& threads,
                                  BendingKernel bending_kernel);
/// bending_residuals.cpp: out[k] = bending k's angle from rest at positions x (rad, wrapped to (-pi, pi]).
void compute_bending_residuals(const Model& model, const std::vector<Eigen::Vector3d>& x, std::vector<double>& out,
                               const Parallelism& threads, BendingKernel bending_kernel);
/// Signed dihedral angle of a bending constraint's four points (rad, in (-pi, pi]); exposed for tests.
double dihedral_angle(const Eigen::Vector3d& wing_a, const Eigen::Vector3d& wing_b, const Eigen::Vector3d& edge_a,
                      const Eigen::Vector3d& edge_b);

// clusters.cpp: shape matching with blended goals (Jacobi over clusters).
/// Shape matching; only the `first_iteration` of a substep fits the clusters whose kinematic members alone fix their
/// fit (later iterations keep those goals: kinematic particles do not move within a substep).
PhaseFailure project_clusters(SubstepContext& ctx, bool first_iteration);
void compute_cluster_residuals(const Model& model, State& state, const Parallelism& threads);

// particle_contacts.cpp / fluid.cpp: neighbour search and the constraints that use it.
void find_particle_neighbours(SubstepContext& ctx);
void project_particle_contacts(SubstepContext& ctx);
void project_fluid_density(SubstepContext& ctx);
void apply_fluid_velocity_effects(SubstepContext& ctx);
/// sum_j |grad_j C_i|^2 for a particle inside a cubic lattice at the rest spacing (the PBF gradient scale).
double lattice_gradient_scale(const FluidSettings& fluid, double particle_mass_kg);
void compute_fluid_residuals(const Model& model, State& state, Workspace& ws, const Parallelism& threads);

// emitters.cpp: fluid emission and removal, and the per-activity particle lists.
/// Rebuilds the lists of active hashed, colliding and fluid particles from State::particle_active.
void refresh_particle_lists(const Model& model, const State& state, Workspace& ws);
/// Deactivates active fluid particles inside the spheres; true when any was removed.
bool remove_fluid(const Model& model, State& state, const std::vector<StepInputs::RemovalSphere>& spheres);
/// Emits what the emitters' rates ask for by the end of `substep`; true when any particle was activated.
bool emit_fluid(SubstepContext& ctx, int substep);

// shape_contacts.cpp: particle-vs-shape contacts.
void update_shape_poses(SubstepContext& ctx);
void detect_shape_contacts(SubstepContext& ctx);
void project_shape_contacts(SubstepContext& ctx);
void export_shape_contacts(SubstepContext& ctx);
}  // namespace eti::sim::detail
