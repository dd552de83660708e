// Shape matching (Mueller et al. 2005) over overlapping clusters with blended goals (seed eq. 4.21). Jacobi over
// clusters: every cluster computes its goals from the same positions, then every particle moves toward the
// stiffness-weighted mean of its goals. Cluster weights m_i / n_i (n_i: clusters holding particle i) make the
// blended correction conserve linear and angular momentum.
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
namespace {
/// Rotation part of A (the R maximising tr(R^T A), warm-started from the cluster's previous rotation), by the
/// rotation-increment iteration of Mueller et al. 2016 ("A robust method to extract the rotational part of
/// deformations") with Newton's step where it is safe when SolverSettings::exact_cluster_rotation is set. Mueller's
/// step omega = g / tr(A R^T), g = sum_i r_i x a_i, takes the curvature as tr(M) I (M = A R^T); it converges linearly
/// at a rate set by the ratio of A's singular values, and the scene's flat tissue clusters (rest spread very unequal
/// along the axes) hit the iteration cap almost every time. The exact curvature is K = tr(M) I - (M + M^T) / 2
/// (second-order term of tr((exp([omega]) R)^T A)); when K is positive definite the Newton step K^-1 g goes uphill and
/// converges quadratically to the same rotation, otherwise (far from the solution, e.g. an inverted cluster) Mueller's
/// step is taken. Always returns a proper rotation.
void extract_rotation(const Eigen::Matrix3d& a, Eigen::Quaterniond& q, bool newton) {
  constexpr double max_newton_angle_rad = 0.5;  // trust region: larger steps are scaled down to this
  for (int iteration = 0; iteration < 20; ++iteration) {
    const Eigen::Matrix3d r = q.toRotationMatrix();
    const Eigen::Vector3d gradient = r.col(0).cross(a.col(0)) + r.col(1).cross(a.col(1)) + r.col(2).cross(a.col(2));
    // Mueller's step (its expression kept as it was, so the plain iteration gives the same bits as before).
    const double denominator = std::abs(r.col(0).dot(a.col(0)) + r.col(1).dot(a.col(1)) + r.col(2).dot(a.col(2)));
    Eigen::Vector3d omega = gradient / (denominator + 1e-300);
    if (newton) {
      const Eigen::Matrix3d m = a * r.transpose();
      Eigen::Matrix3d curvature = -0.5 * (m + m.transpose());
      curvature.diagonal().array() += m.trace();
      const Eigen::LLT<Eigen::Matrix3d> cholesky(curvature);
      if (cholesky.info() == Eigen::Success) {
        const Eigen::Vector3d step = cholesky.solve(gradient);
        const double length = step.norm();
        if (std::isfinite(length))
          omega = length > max_newton_angle_rad ? Eigen::Vector3d(step * (max_newton_angle_rad / length)) : step;
      }
    }
    const double angle = omega.norm();
    if (angle < 1e-12) break;
    q = Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega / angle)) * q;
    q.normalize();
  }
}

/// What a cluster fit costs in units of a cheap per-particle loop item (Parallelism::heavier).
constexpr std::int64_t kClusterFitWeight = 32;
/// Fits are dealt to the threads in runs of this many: clusters of one body (the tongue's, the held ones) lie side by
/// side and cost differently, so halves of the index range were unequal.
constexpr std::int64_t kClusterChunk = 8;

/// The rotation fit's checks: degenerate (A of rank <= 1: no rotation defined) or inverted; else extracts the rotation.
SolverStatus rotation_of(const Eigen::Matrix3d& a, bool volumetric, bool newton, Eigen::Quaterniond& rotation) {
  const Eigen::Matrix3d ata = a.transpose() * a;
  const double i1 = ata.trace();
  const double i2 = 0.5 * (i1 * i1 - (ata * ata).trace());
  if (!(i1 > 0.0) || !(i2 > 1e-16 * i1 * i1) || !std::isfinite(i1)) return SolverStatus::degenerate_cluster;
  const SolverStatus status =
      volumetric && a.determinant() < -1e-9 * i1 * std::sqrt(i1) ? SolverStatus::inverted_cluster : SolverStatus::ok;
  extract_rotation(a, rotation, newton);
  return status;
}

/// Weight of the kinematic members relative to the others when they alone leave the rotation free (collinear).
constexpr double kKinematicFitWeight = 1e6;

/// Cluster c with kinematic members, which weigh infinitely (see ClusterSet::member_kinematic): the centre is
/// theirs, and so is the rotation when they span more than a line; so their goals are where they are held.
SolverStatus fit_held_cluster(const ClusterSet& set, std::size_t c, const std::vector<Eigen::Vector3d>& p, bool newton,
                              Eigen::Quaterniond& rotation, ClusterGoalFrame& goals) {
  const auto begin = static_cast<std::size_t>(set.offsets[c]);
  const auto end = static_cast<std::size_t>(set.offsets[c + 1]);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (std::size_t k = begin; k < end; ++k)
    if (set.member_kinematic[k]) centre += set.member_weights[k] * p[static_cast<std::size_t>(set.members[k])];
  centre /= set.kinematic_total_weights[c];
  const Eigen::Vector3d& rest_centre = set.kinematic_rest_offsets_m[c];  // in the cluster's rest offsets
  const bool kinematic_only = set.kinematic_fixes_rotation[c] != 0;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  for (std::size_t k = begin; k < end; ++k) {
    const bool kinematic = set.member_kinematic[k] != 0;
    if (kinematic_only && !kinematic) continue;
    const double weight = set.member_weights[k] * (kinematic && !kinematic_only ? kKinematicFitWeight : 1.0);
    a += (weight * (p[static_cast<std::size_t>(set.members[k])] - centre)) *
         (set.member_rest_offsets_m[k] - rest_centre).transpose();
  }
  const SolverStatus status = rotation_of(a, set.volumetric[c] != 0 && !kinematic_only, newton, rotation);
  goals = {rotation.toRotationMatrix(), centre, rest_centre};
  return status;
}

/// Cluster c held by one kinematic frame (ClusterSet::holding_frames): its fit is that frame's pose composed with the
/// fit made at build.
SolverStatus fit_frame_held_cluster(const ClusterSet& set, std::size_t c, const Pose& frame,
                                    Eigen::Quaterniond& rotation, ClusterGoalFrame& goals) {
  const Pose fit = frame * set.held_fits[c];
  rotation = fit.orientation;
  goals = {fit.orientation.toRotationMatrix(), fit.position, set.kinematic_rest_offsets_m[c]};
  return SolverStatus::ok;
}

/// Fits cluster c to positions p (kinematic frames at `frames`, where they put their particles), updates its
/// rotation and writes where its goals are (`goals`; unset for a degenerate cluster).
SolverStatus fit_cluster(const ClusterSet& set, std::size_t c, const std::vector<Eigen::Vector3d>& p,
                         const std::vector<Pose>& frames, bool newton, Eigen::Quaterniond& rotation,
                         ClusterGoalFrame& goals) {
  const auto begin = static_cast<std::size_t>(set.offsets[c]);
  const auto end = static_cast<std::size_t>(set.offsets[c + 1]);
  if (set.holding_frames[c] >= 0)
    return fit_frame_held_cluster(set, c, frames[static_cast<std::size_t>(set.holding_frames[c])], rotation, goals);
  if (set.kinematic_total_weights[c] > 0.0) return fit_held_cluster(set, c, p, newton, rotation, goals);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (std::size_t k = begin; k < end; ++k)
    centre += set.member_weights[k] * p[static_cast<std::size_t>(set.members[k])];
  centre /= set.total_weights[c];
  // A = sum_k (w_k (p_k - c)) r_k^T, accumulated in nine scalars: Eigen's expression for the same sum went through
  // stack temporaries whose mixed-width stores stalled every load (a third of the scene's cluster time). Same
  // operations in the same order per element, so the sums are bit-identical to the matrix expression.
  double a00 = 0.0, a01 = 0.0, a02 = 0.0, a10 = 0.0, a11 = 0.0, a12 = 0.0, a20 = 0.0, a21 = 0.0, a22 = 0.0;
  for (std::size_t k = begin; k < end; ++k) {
    const Eigen::Vector3d& x = p[static_cast<std::size_t>(set.members[k])];
    const double weight = set.member_weights[k];
    const double d0 = weight * (x.x() - centre.x());
    const double d1 = weight * (x.y() - centre.y());
    const double d2 = weight * (x.z() - centre.z());
    const Eigen::Vector3d& r = set.member_rest_offsets_m[k];
    a00 += d0 * r.x();
    a01 += d0 * r.y();
    a02 += d0 * r.z();
    a10 += d1 * r.x();
    a11 += d1 * r.y();
    a12 += d1 * r.z();
    a20 += d2 * r.x();
    a21 += d2 * r.y();
    a22 += d2 * r.z();
  }
  Eigen::Matrix3d a;
  a << a00, a01, a02, a10, a11, a12, a20, a21, a22;
  // Degenerate: the particles collapsed onto a line or a point (A has rank <= 1), so no rotation is defined. A point
  // is judged against the cluster's rest size: rounding of the centre leaves |A| a few ulps from zero, not zero.
  const Eigen::Matrix3d ata = a.transpose() * a;
  const double i1 = ata.trace();
  const double i2 = 0.5 * (i1 * i1 - (ata * ata).trace());
  const double rest_spread = set.rest_spreads[c];
  if (!(i1 > 1e-16 * rest_spread * rest_spread) || !(i2 > 1e-16 * i1 * i1) || !std::isfinite(i1))
    return SolverStatus::degenerate_cluster;
  const SolverStatus status = set.volumetric[c] && a.determinant() < -1e-9 * i1 * std::sqrt(i1)
                                  ? SolverStatus::inverted_cluster
                                  : SolverStatus::ok;
  extract_rotation(a, rotation, newton);
  goals = {rotation.toRotationMatrix(), centre, Eigen::Vector3d::Zero()};
  return status;
}
}  // namespace

PhaseFailure project_clusters(SubstepContext& ctx, bool first_iteration) {
  const ClusterSet& set = ctx.model.clusters;
  Workspace& ws = ctx.ws;
  auto& p = ws.predicted;
  const auto cluster_count = static_cast<std::int64_t>(set.size());
  // A fit costs about as much as 32 particle updates: with the particle threshold the ETI scenes' 239-635 clusters
  // all ran on one thread (1024 items), a third of the frame.
  const Parallelism fits = ctx.threads.heavier(kClusterFitWeight);
  parallel_for_interleaved(cluster_count, fits, kClusterChunk, [&](std::int64_t c) {
    const auto index = static_cast<std::size_t>(c);
    // A cluster whose kinematic members alone fix its fit keeps the goals of the substep's first iteration: they do
    // not move within a substep (its status stands too).
    if (set.kinematic_fixes_rotation[index] && !first_iteration) return;
    ws.cluster_status[index] = static_cast<std::uint8_t>(
        fit_cluster(set, index, p, ws.substep_end_frames, ctx.model.settings.exact_cluster_rotation,
                    ctx.state.cluster_rotations[index], ws.cluster_goal_frames[index]));
  });
  const bool recover = ctx.model.settings.inverted_clusters == InvertedClusterPolicy::recover;
  const std::int64_t bad = parallel_first_failure(cluster_count, ctx.threads, [&](std::int64_t c) {
    const auto status = static_cast<SolverStatus>(ws.cluster_status[static_cast<std::size_t>(c)]);
    return status == SolverStatus::degenerate_cluster || (status == SolverStatus::inverted_cluster && !recover);
  });
  if (bad >= 0) {
    const auto status = static_cast<SolverStatus>(ws.cluster_status[static_cast<std::size_t>(bad)]);
    return {status, status == SolverStatus::degenerate_cluster
                        ? fmt::format("cluster {} degenerated: its particles collapsed onto a line or a point", bad)
                        : fmt::format("cluster {} inverted: its particles were pushed through each other", bad)};
  }
  const auto& w = ctx.model.inverse_masses_per_kg;
  const bool compliant = !set.compliance.empty();
  const double inverse_h2 = 1.0 / (ctx.h * ctx.h);
  if (ws.blend_split_threads != ctx.threads.threads) {
    std::vector<std::int64_t> cost_prefix(ws.clustered_particles.size() + 1, 0);
    for (std::size_t r = 0; r < ws.clustered_particles.size(); ++r) {
      const auto i = static_cast<std::size_t>(ws.clustered_particles[r]);
      const std::int64_t slots =
          set.frame_held_rows[i] >= 0 ? 1 : set.particle_offsets[i + 1] - set.particle_offsets[i];
      cost_prefix[r + 1] = cost_prefix[r] + 1 + slots;
    }
    ws.blend_splits = balanced_chunks(cost_prefix, std::max(1, ctx.threads.threads));
    ws.blend_split_threads = ctx.threads.threads;
  }
  parallel_for_ranges(ws.blend_splits, ctx.threads, [&](std::int64_t r) {
    const auto i = static_cast<std::size_t>(ws.clustered_particles[static_cast<std::size_t>(r)]);
    const auto begin = static_cast<std::size_t>(set.particle_offsets[i]);
    const auto end = static_cast<std::size_t>(set.particle_offsets[i + 1]);
    const auto shares = static_cast<double>(end - begin);
    if (const std::int32_t held = set.frame_held_rows[i]; held >= 0) {  // all its clusters held by one frame
      const auto row = static_cast<std::size_t>(held);
      const Pose& frame = ws.substep_end_frames[static_cast<std::size_t>(set.frame_held_frames[row])];
      const double stiffness = set.frame_held_stiffness[row];
      p[i] += (frame.rotate(set.frame_held_targets_m[row]) + stiffness * frame.position - stiffness * p[i]) / shares;
      return;
    }
    Eigen::Vector3d correction = Eigen::Vector3d::Zero();
    for (std::size_t s = begin; s < end; ++s) {
      const auto c = static_cast<std::size_t>(ws.blend_clusters[s]);
      const Eigen::Vector3d goal = ws.cluster_goal_frames[c].goal(ws.blend_rest_offsets_m[s]);
      if (compliant && set.compliance[c] >= 0.0) {
        // Zero-length XPBD spring to the goal; the particle's mass is split over its `shares` clusters (so with
        // compliance 0 this is the PBD alpha = 1 blend).
        const double alpha_tilde = set.compliance[c] * inverse_h2;
        Eigen::Vector3d& lambda = ws.cluster_lambdas[s];
        if (first_iteration) lambda.setZero();  // each substep starts from zero (here, not in a pass of its own)
        const Eigen::Vector3d d_lambda = ((goal - p[i]) - alpha_tilde * lambda) / (shares * w[i] + alpha_tilde);
        lambda += d_lambda;
        correction += (shares * w[i]) * d_lambda;
      } else {
        correction += set.stiffness[c] * (goal - p[i]);
      }
    }
    p[i] += correction / shares;
  });
  return {};
}

void compute_cluster_residuals(const Model& model, State& state, const Parallelism& threads) {
  const ClusterSet& set = model.clusters;
  auto& out = state.residuals.cluster_max_goal_distance_m;
  out.resize(set.size());
  parallel_for(static_cast<std::int64_t>(set.size()), threads.heavier(kClusterFitWeight), [&](std::int64_t c) {
    const auto index = static_cast<std::size_t>(c);
    Eigen::Quaterniond rotation = state.cluster_rotations[index];  // a copy: residuals never change the state
    ClusterGoalFrame goals;
    const SolverStatus status = fit_cluster(set, index, state.positions_m, state.frame_poses,
                                            model.settings.exact_cluster_rotation, rotation, goals);
    double worst = std::numeric_limits<double>::infinity();  // no fit: unbounded error
    if (status != SolverStatus::degenerate_cluster) {
      worst = 0.0;
      for (auto k = static_cast<std::size_t>(set.offsets[index]); k < static_cast<std::size_t>(set.offsets[index + 1]);
           ++k)
        worst = std::max(worst, (goals.goal(set.member_rest_offsets_m[k]) -
                                 state.positions_m[static_cast<std::size_t>(set.members[k])])
                                    .norm());
    }
    out[index] = worst;
  });
}
}  // namespace eti::sim::detail
