// One frame: substeps of semi-implicit prediction, collision detection, constraint iterations and velocity update
// (seed Algorithm 2 with substepping, Macklin et al. 2019). Only phases the model declares run or allocate.
#include "eti/sim/step.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "eti/common/error.hpp"
#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim {
namespace {
using detail::Workspace;
using Clock = std::chrono::steady_clock;

double elapsed_ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

void check_state_fits(const Model& model, const State& state) {
  const std::size_t n = model.particle_count();
  if (state.positions_m.size() != n || state.velocities_m_per_s.size() != n ||
      state.frame_poses.size() != model.initial_frame_poses.size() ||
      state.cluster_rotations.size() != model.clusters.size() ||
      state.distance_lambdas.size() != model.distances.size() ||
      state.attachment_lambdas.size() != model.particle_attachments.size() ||
      state.bending_lambdas.size() != model.bendings.size() ||
      state.frame_attachment_lambdas.size() != model.frame_attachments.size() || state.particle_active.size() != n ||
      state.emitter_counters.size() != model.emitters.size())
    throw Error(
        fmt::format("step: the state does not belong to this model ({} particles in the state, {} in the model)",
                    state.positions_m.size(), n));
}

std::vector<Pose> checked_targets(const Model& model, const State& state, const StepInputs& inputs) {
  if (inputs.frame_poses.empty()) return state.frame_poses;
  if (inputs.frame_poses.size() != model.initial_frame_poses.size())
    throw Error(fmt::format("step inputs: {} frame poses given, the model has {} frames", inputs.frame_poses.size(),
                            model.initial_frame_poses.size()));
  std::vector<Pose> targets = inputs.frame_poses;
  for (std::size_t f = 0; f < targets.size(); ++f) {
    Pose& pose = targets[f];
    if (!pose.position.allFinite() || !pose.orientation.coeffs().allFinite() ||
        std::abs(pose.orientation.norm() - 1.0) > 1e-6)
      throw Error(fmt::format("step inputs: frame {} pose must be finite with a unit quaternion", f));
    pose.orientation.normalize();
  }
  return targets;
}

Pose interpolate(const Pose& from, const Pose& to, double t) {
  if (t <= 0.0) return from;
  if (t >= 1.0) return to;
  return {(1.0 - t) * from.position + t * to.position, from.orientation.slerp(t, to.orientation)};
}

/// Workspace::shape_lists: which shapes each distinct channel set meets.
void plan_shape_lists(const Model& model, Workspace& ws) {
  std::vector<std::uint32_t> list_channels;
  ws.particle_shape_lists.assign(model.particle_count(), Workspace::no_shapes);
  for (std::size_t i = 0; i < model.particle_count(); ++i) {
    const std::uint32_t channels = model.phases[i].channels;
    if (channels == 0) continue;
    auto known = std::find(list_channels.begin(), list_channels.end(), channels);
    if (known == list_channels.end()) {
      std::vector<std::int32_t> shapes;
      for (std::size_t s = 0; s < model.shapes.size(); ++s)
        if (model.shapes[s].material.channels & channels) shapes.push_back(static_cast<std::int32_t>(s));
      if (shapes.empty()) continue;
      if (ws.shape_lists.size() == Workspace::no_shapes)
        throw Error("step: more than 65,534 distinct collision channel sets among the particles");
      ws.shape_lists.push_back(std::move(shapes));
      list_channels.push_back(channels);
      known = list_channels.end() - 1;
    }
    ws.particle_shape_lists[i] = static_cast<std::uint16_t>(known - list_channels.begin());
  }
}

void prepare(const Model& model, Workspace& ws) {
  if (ws.prepared_for == &model && ws.predicted.size() == model.particle_count()) return;
  ws = Workspace{};
  ws.prepared_for = &model;
  const std::size_t n = model.particle_count();
  ws.predicted.resize(n);
  if (!model.shapes.empty()) {
    ws.shape_begin_poses.resize(model.shapes.size());
    ws.shape_end_poses.resize(model.shapes.size());
    ws.shape_boxes.resize(model.shapes.size());
    ws.shape_motion_bounds_m.resize(model.shapes.size());
    ws.contact_slots.resize(n * static_cast<std::size_t>(model.settings.max_shape_contacts_per_particle));
    ws.contact_counts.assign(n, 0);
    plan_shape_lists(model, ws);
  }
  if (!model.distances.empty() || !model.particle_attachments.empty() || !model.bendings.empty())
    detail::plan_gauss_seidel(model, ws);
  if (!model.clusters.empty()) {
    ws.cluster_goal_frames.resize(model.clusters.size());
    ws.cluster_status.resize(model.clusters.size());
    const ClusterSet& set = model.clusters;
    ws.blend_clusters.resize(set.particle_slots.size());
    ws.blend_rest_offsets_m.resize(set.particle_slots.size());
    for (std::size_t s = 0; s < set.particle_slots.size(); ++s) {
      const auto slot = static_cast<std::size_t>(set.particle_slots[s]);
      ws.blend_clusters[s] = set.member_clusters[slot];
      ws.blend_rest_offsets_m[s] = set.member_rest_offsets_m[slot];
    }
    if (!set.compliance.empty()) ws.cluster_lambdas.resize(set.particle_slots.size());
    for (std::size_t i = 0; i < n; ++i)
      if (model.clusters.particle_offsets[i + 1] > model.clusters.particle_offsets[i] &&
          model.inverse_masses_per_kg[i] > 0.0)
        ws.clustered_particles.push_back(static_cast<std::int32_t>(i));
  }
  if (model.fluid) {
    const std::size_t rows = model.fluid_particles.size();
    ws.fluid_densities.resize(rows);
    ws.fluid_lambdas.resize(rows);
    ws.fluid_velocities.resize(rows);
    ws.deltas_fluid.resize(rows);
    if (model.fluid->vorticity_epsilon > 0.0) ws.fluid_vorticities.resize(rows);
  }
  ws.lists_stale = true;
}

SolverStatus fail(State& state, SolverStatus status, std::string message) {
  state.status = status;
  state.failure = std::move(message);
  return status;
}

/// Distance, attachment and bending multipliers live in the Gauss-Seidel plan during the substeps and are stored in
/// the State after the last one (rows that can never move keep 0).
void reset_lambdas(State& state) {
  std::fill(state.frame_attachment_lambdas.begin(), state.frame_attachment_lambdas.end(), 0.0);
}

// The frames' poses at the start and end of substep s (of the frame's substeps), interpolated toward the targets.
void interpolate_substep_frames(Workspace& ws, const std::vector<Pose>& targets, int s, int substeps) {
  const double t0 = static_cast<double>(s) / substeps;
  const double t1 = static_cast<double>(s + 1) / substeps;
  for (std::size_t f = 0; f < targets.size(); ++f) {
    ws.substep_begin_frames[f] = interpolate(ws.frame_start[f], targets[f], t0);
    ws.substep_end_frames[f] = interpolate(ws.frame_start[f], targets[f], t1);
  }
}

// What the phases of one substep share besides the solver context.
struct Substep {
  detail::SubstepContext& ctx;
  detail::Parallelism light;  // for loops of a few flops per particle
  int index = 0;
};

// Prediction (semi-implicit Euler): v += h g, p = x + h v; pinned and inactive particles stay, kinematic ones follow
// frames. Fails on a non-finite prediction.
SolverStatus predict(const Substep& sub) {
  const Model& model = sub.ctx.model;
  State& state = sub.ctx.state;
  Workspace& ws = sub.ctx.ws;
  const double h = sub.ctx.h;
  const auto n = static_cast<std::int64_t>(model.particle_count());
  const auto& w = model.inverse_masses_per_kg;
  const auto& x = state.positions_m;
  auto& v = state.velocities_m_per_s;
  auto& p = ws.predicted;
  const auto& active = state.particle_active;
  detail::parallel_for(n, sub.light, [&](std::int64_t k) {
    const auto i = static_cast<std::size_t>(k);
    if (w[i] > 0.0 && active[i]) {
      v[i] += h * model.settings.gravity_m_per_s2;
      p[i] = x[i] + h * v[i];
    } else {
      p[i] = x[i];
    }
  });
  detail::parallel_for(static_cast<std::int64_t>(model.kinematic_bindings.size()), sub.light, [&](std::int64_t k) {
    const KinematicBinding& binding = model.kinematic_bindings[static_cast<std::size_t>(k)];
    p[static_cast<std::size_t>(binding.particle)] =
        ws.substep_end_frames[static_cast<std::size_t>(binding.frame)].apply(binding.local_offset_m);
  });
  const std::int64_t wild = detail::parallel_first_failure(
      n, sub.light, [&](std::int64_t k) { return !p[static_cast<std::size_t>(k)].allFinite(); });
  if (wild >= 0)
    return fail(state, SolverStatus::non_finite,
                fmt::format("particle {} predicted a non-finite position in frame {} substep {}", wild, state.frame,
                            sub.index));
  return SolverStatus::ok;
}

// Shape contacts and particle neighbours at the predicted positions; adds the neighbour rows that hit their cap.
void detect_collisions(const Substep& sub, std::uint64_t& capped_rows) {
  const Model& model = sub.ctx.model;
  Workspace& ws = sub.ctx.ws;
  if (!model.shapes.empty()) {
    detail::update_shape_poses(sub.ctx);
    detail::detect_shape_contacts(sub.ctx);
  }
  if (!ws.hashed_particles.empty()) {
    detail::find_particle_neighbours(sub.ctx);
    capped_rows += static_cast<std::uint64_t>(ws.contact_neighbours.capped_rows + ws.fluid_neighbours.capped_rows);
  }
}

// The constraint sweeps: distances and bendings (Gauss-Seidel), frame attachments, clusters, fluid density, particle
// and shape contacts. Fails when a cluster fit does.
SolverStatus project_constraints(const Substep& sub) {
  const Model& model = sub.ctx.model;
  const SolverSettings& settings = model.settings;
  Workspace& ws = sub.ctx.ws;
  const int fluid_iterations = model.fluid ? settings.fluid_iteration_count() : 0;
  const int sweeps = std::max(settings.iterations, fluid_iterations);
  for (int iteration = 0; iteration < sweeps; ++iteration) {
    if (iteration < settings.iterations) {
      if (!ws.gauss_seidel.distances.empty() || !ws.gauss_seidel.bendings.empty())
        detail::project_gauss_seidel(sub.ctx);
      if (!model.frame_attachments.empty()) detail::project_frame_attachments(sub.ctx);
      if (!model.clusters.empty()) {
        const detail::PhaseFailure failure = detail::project_clusters(sub.ctx, iteration == 0);
        if (failure.status != SolverStatus::ok)
          return fail(sub.ctx.state, failure.status,
                      fmt::format("{} (frame {} substep {})", failure.message, sub.ctx.state.frame, sub.index));
      }
    }
    if (iteration < fluid_iterations) detail::project_fluid_density(sub.ctx);
    if (model.particle_collisions) detail::project_particle_contacts(sub.ctx);
    if (!model.shapes.empty()) detail::project_shape_contacts(sub.ctx);
  }
  if (sub.index + 1 == settings.substeps) detail::store_gauss_seidel_lambdas(sub.ctx);  // State keeps the last's
  return SolverStatus::ok;
}

// Velocity update v = damping (p - x) / h, x = p; nothing is committed if any particle went non-finite or too fast.
SolverStatus update_velocities(const Substep& sub) {
  const Model& model = sub.ctx.model;
  const SolverSettings& settings = model.settings;
  State& state = sub.ctx.state;
  const double h = sub.ctx.h;
  const double damping = std::exp(-settings.damping_per_s * h);
  const auto n = static_cast<std::int64_t>(model.particle_count());
  const auto& w = model.inverse_masses_per_kg;
  auto& x = state.positions_m;
  auto& v = state.velocities_m_per_s;
  const auto& p = sub.ctx.ws.predicted;
  const double max_speed_sq = settings.max_speed_m_per_s * settings.max_speed_m_per_s;
  const std::int64_t bad = detail::parallel_first_failure(n, sub.light, [&](std::int64_t k) {
    const auto i = static_cast<std::size_t>(k);
    const Eigen::Vector3d velocity = (p[i] - x[i]) / h;
    return !p[i].allFinite() || !velocity.allFinite() || velocity.squaredNorm() > max_speed_sq;
  });
  if (bad >= 0) {
    const auto i = static_cast<std::size_t>(bad);
    const Eigen::Vector3d velocity = (p[i] - x[i]) / h;
    if (!p[i].allFinite() || !velocity.allFinite())
      return fail(
          state, SolverStatus::non_finite,
          fmt::format("particle {} reached a non-finite position in frame {} substep {}", bad, state.frame, sub.index));
    return fail(state, SolverStatus::exploding,
                fmt::format("particle {} reached {:.3g} m/s (limit {:.3g} m/s) in frame {} substep {}", bad,
                            velocity.norm(), settings.max_speed_m_per_s, state.frame, sub.index));
  }
  detail::parallel_for(n, sub.light, [&](std::int64_t k) {
    const auto i = static_cast<std::size_t>(k);
    v[i] = w[i] > 0.0 ? Eigen::Vector3d(damping * (p[i] - x[i]) / h) : Eigen::Vector3d((p[i] - x[i]) / h);
    x[i] = p[i];
  });
  if (model.fluid) detail::apply_fluid_velocity_effects(sub.ctx);
  state.frame_poses = sub.ctx.ws.substep_end_frames;
  return SolverStatus::ok;
}

// After the last substep: the contacts, counters and time of the frame, and the residuals when asked for.
void finish_frame(detail::SubstepContext& ctx, const ExecutionOptions& options, std::uint64_t capped_rows) {
  const Model& model = ctx.model;
  State& state = ctx.state;
  if (!model.shapes.empty()) {
    detail::export_shape_contacts(ctx);
  } else {
    state.contacts.clear();
  }
  state.neighbour_capped_rows = capped_rows;
  ++state.frame;
  state.time_s = static_cast<double>(state.frame) * model.settings.frame_dt_s;
  state.last_substep_dt_s = ctx.h;
  if (options.compute_residuals) {
    detail::compute_constraint_residuals(model, state, ctx.threads, ctx.bending_kernel);
    if (!model.clusters.empty()) detail::compute_cluster_residuals(model, state, ctx.threads);
    if (model.fluid) detail::compute_fluid_residuals(model, state, ctx.ws, ctx.threads);
  }
}
}  // namespace

// A frame is its substeps, each a list of phases: frames interpolated, fluid emitted and lists refreshed, prediction,
// collision detection, constraint projection, velocity update; then the frame's contacts and counters.
SolverStatus step(const Model& model, State& state, const StepInputs& inputs, const ExecutionOptions& options) {
  check_state_fits(model, state);
  const std::vector<Pose> targets = checked_targets(model, state, inputs);
  if (!state.ok()) return state.status;
  const auto frame_started = Clock::now();
  StepTiming timing;

  Workspace& ws = state.scratch.get();
  prepare(model, ws);
  const detail::Parallelism threads{options.threads > 0 ? options.threads : eti::free_cores(),
                                    options.min_parallel_items, options.team_policy};
  // Loops of a few flops per particle (prediction, checks, velocity update) only pay for a team when long: 4096
  // items (term-default's 13,400 particles: velocities 0.70 -> 0.41 ms/frame at 2 threads; 32768 kept them serial).
  const detail::Parallelism light{threads.threads, 4 * options.min_parallel_items, options.team_policy};
  if (detail::remove_fluid(model, state, inputs.fluid_removals)) ws.lists_stale = true;
  detail::SubstepContext ctx{
      model, state, ws, model.substep_dt_s(), threads, detail::resolve_bending_kernel(options.bending_kernel)};

  std::uint64_t capped_rows = 0;
  ws.frame_start = state.frame_poses;
  ws.substep_begin_frames.resize(targets.size());
  ws.substep_end_frames.resize(targets.size());
  for (int s = 0; s < model.settings.substeps; ++s) {
    const Substep sub{ctx, light, s};
    interpolate_substep_frames(ws, targets, s, model.settings.substeps);
    if (!model.emitters.empty() && detail::emit_fluid(ctx, s)) ws.lists_stale = true;
    if (ws.lists_stale) {
      detail::refresh_particle_lists(model, state, ws);
      ws.lists_stale = false;
    }

    auto phase_started = Clock::now();
    if (predict(sub) != SolverStatus::ok) return state.status;
    reset_lambdas(state);
    detail::reset_gauss_seidel_lambdas(ws);
    detect_collisions(sub, capped_rows);
    timing.collision_detection_ms += elapsed_ms(phase_started);

    phase_started = Clock::now();
    if (project_constraints(sub) != SolverStatus::ok) return state.status;
    timing.constraints_ms += elapsed_ms(phase_started);

    phase_started = Clock::now();
    if (update_velocities(sub) != SolverStatus::ok) return state.status;
    timing.velocity_update_ms += elapsed_ms(phase_started);
  }
  finish_frame(ctx, options, capped_rows);
  timing.total_ms = elapsed_ms(frame_started);
  state.timing = timing;
  return state.status;
}
}  // namespace eti::sim
