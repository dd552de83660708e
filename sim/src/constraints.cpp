// Distance, particle attachment, bending and frame attachment constraints: coloured Gauss-Seidel projections with
// PBD stiffness or XPBD compliance (Macklin et al. 2016), and their residuals.
#include <cmath>
#include <numbers>

#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
namespace {
/// The multiplier increment of one projection: PBD scales the plain correction by k; XPBD adds the compliance term.
inline double lambda_increment(const Stiffness& stiffness, double c, double gradient_weight, double lambda,
                               double inverse_h2) {
  if (stiffness.kind == Stiffness::Kind::pbd) return -stiffness.value * c / gradient_weight;
  const double alpha_tilde = stiffness.value * inverse_h2;
  return (-c - alpha_tilde * lambda) / (gradient_weight + alpha_tilde);
}

template <class Body>
void for_each_colour(const Model::Colouring& colouring, const Parallelism& threads, Body&& body) {
  for (std::size_t k = 0; k + 1 < colouring.colour_starts.size(); ++k) {
    const std::int32_t begin = colouring.colour_starts[k];
    const std::int32_t end = colouring.colour_starts[k + 1];
    parallel_for(end - begin, threads,
                 [&](std::int64_t r) { body(colouring.order[static_cast<std::size_t>(begin + r)]); });
  }
}

void project_distance_list(const std::vector<DistanceConstraint>& list, const Model::Colouring& colouring,
                           std::vector<double>& lambdas, SubstepContext& ctx) {
  auto& p = ctx.ws.predicted;
  const auto& w = ctx.model.inverse_masses_per_kg;
  const double inverse_h2 = 1.0 / (ctx.h * ctx.h);
  for_each_colour(colouring, ctx.threads, [&](std::int32_t index) {
    const DistanceConstraint& d = list[static_cast<std::size_t>(index)];
    const auto a = static_cast<std::size_t>(d.a);
    const auto b = static_cast<std::size_t>(d.b);
    const double weight = w[a] + w[b];
    if (weight == 0.0) return;
    const Eigen::Vector3d delta = p[a] - p[b];
    const double length = delta.norm();
    if (length < 1e-12) return;  // direction undefined; neighbours will separate them
    const double c = length - d.rest_length_m;
    const Stiffness& stiffness = c > 0.0 ? d.stretch : d.compress;
    double& lambda = lambdas[static_cast<std::size_t>(index)];
    const double increment = lambda_increment(stiffness, c, weight, lambda, inverse_h2);
    lambda += increment;
    const Eigen::Vector3d correction = (increment / length) * delta;
    p[a] += w[a] * correction;
    p[b] -= w[b] * correction;
  });
}

}  // namespace

/// Gradients of the signed dihedral angle (Bridson et al. 2003 bending modes; sign checked against finite
/// differences in the tests).
DihedralGradient dihedral_with_gradient(const Eigen::Vector3d& x1, const Eigen::Vector3d& x2, const Eigen::Vector3d& x3,
                                        const Eigen::Vector3d& x4) {
  DihedralGradient r{};
  const Eigen::Vector3d e = x4 - x3;
  const double e_length = e.norm();
  const Eigen::Vector3d n1 = (x1 - x3).cross(x1 - x4);
  const Eigen::Vector3d n2 = (x2 - x4).cross(x2 - x3);
  const double n1_sq = n1.squaredNorm();
  const double n2_sq = n2.squaredNorm();
  if (e_length < 1e-12 || n1_sq < 1e-24 || n2_sq < 1e-24) {
    r.valid = false;
    return r;
  }
  // atan2 is invariant to the common positive factor 1 / (|n1| |n2|), so neither normal needs normalising.
  const double inverse_e = 1.0 / e_length;
  r.angle = fast_atan2(n1.cross(n2).dot(e) * inverse_e, n1.dot(n2));
  const Eigen::Vector3d a = n1 / n1_sq;
  const Eigen::Vector3d b = n2 / n2_sq;
  r.g_wing_a = -e_length * a;
  r.g_wing_b = -e_length * b;
  r.g_edge_a = -((x1 - x4).dot(e) * inverse_e * a + (x2 - x4).dot(e) * inverse_e * b);
  r.g_edge_b = (x1 - x3).dot(e) * inverse_e * a + (x2 - x3).dot(e) * inverse_e * b;
  r.valid = true;
  return r;
}

double wrap_angle(double angle) {
  constexpr double pi = std::numbers::pi;
  if (angle > pi) return angle - 2.0 * pi;
  if (angle <= -pi) return angle + 2.0 * pi;
  return angle;
}

double dihedral_angle(const Eigen::Vector3d& wing_a, const Eigen::Vector3d& wing_b, const Eigen::Vector3d& edge_a,
                      const Eigen::Vector3d& edge_b) {
  // dihedral_with_gradient's angle, operation for operation, without the gradients (the per-frame residuals of every
  // bending row were a fifth of the cloth's step).
  const Eigen::Vector3d e = edge_b - edge_a;
  const double e_length = e.norm();
  const Eigen::Vector3d n1 = (wing_a - edge_a).cross(wing_a - edge_b);
  const Eigen::Vector3d n2 = (wing_b - edge_b).cross(wing_b - edge_a);
  if (e_length < 1e-12 || n1.squaredNorm() < 1e-24 || n2.squaredNorm() < 1e-24) return 0.0;
  const double inverse_e = 1.0 / e_length;
  return fast_atan2(n1.cross(n2).dot(e) * inverse_e, n1.dot(n2));
}

void project_distances(SubstepContext& ctx) {
  project_distance_list(ctx.model.distances, ctx.model.distance_colouring, ctx.state.distance_lambdas, ctx);
  project_distance_list(ctx.model.particle_attachments, ctx.model.attachment_colouring, ctx.state.attachment_lambdas,
                        ctx);
}

void project_bendings(SubstepContext& ctx) {
  auto& p = ctx.ws.predicted;
  const auto& w = ctx.model.inverse_masses_per_kg;
  const double inverse_h2 = 1.0 / (ctx.h * ctx.h);
  for_each_colour(ctx.model.bending_colouring, ctx.threads, [&](std::int32_t index) {
    const BendingConstraint& bc = ctx.model.bendings[static_cast<std::size_t>(index)];
    const auto i1 = static_cast<std::size_t>(bc.wing_a);
    const auto i2 = static_cast<std::size_t>(bc.wing_b);
    const auto i3 = static_cast<std::size_t>(bc.edge_a);
    const auto i4 = static_cast<std::size_t>(bc.edge_b);
    const DihedralGradient g = dihedral_with_gradient(p[i1], p[i2], p[i3], p[i4]);
    if (!g.valid) return;
    const double weight = w[i1] * g.g_wing_a.squaredNorm() + w[i2] * g.g_wing_b.squaredNorm() +
                          w[i3] * g.g_edge_a.squaredNorm() + w[i4] * g.g_edge_b.squaredNorm();
    if (weight < 1e-30) return;
    const double c = wrap_angle(g.angle - bc.rest_angle_rad);
    double& lambda = ctx.state.bending_lambdas[static_cast<std::size_t>(index)];
    const double increment = lambda_increment(bc.stiffness, c, weight, lambda, inverse_h2);
    lambda += increment;
    p[i1] += (w[i1] * increment) * g.g_wing_a;
    p[i2] += (w[i2] * increment) * g.g_wing_b;
    p[i3] += (w[i3] * increment) * g.g_edge_a;
    p[i4] += (w[i4] * increment) * g.g_edge_b;
  });
}

void project_frame_attachments(SubstepContext& ctx) {
  auto& p = ctx.ws.predicted;
  const auto& w = ctx.model.inverse_masses_per_kg;
  const double inverse_h2 = 1.0 / (ctx.h * ctx.h);
  for_each_colour(ctx.model.frame_attachment_colouring, ctx.threads, [&](std::int32_t index) {
    const FrameAttachment& fa = ctx.model.frame_attachments[static_cast<std::size_t>(index)];
    const auto i = static_cast<std::size_t>(fa.particle);
    if (w[i] == 0.0) return;
    const Eigen::Vector3d target =
        ctx.ws.substep_end_frames[static_cast<std::size_t>(fa.frame)].apply(fa.local_offset_m);
    const Eigen::Vector3d delta = p[i] - target;
    const double length = delta.norm();
    if (length < 1e-15) return;
    double& lambda = ctx.state.frame_attachment_lambdas[static_cast<std::size_t>(index)];
    const double increment = lambda_increment(fa.stiffness, length, w[i], lambda, inverse_h2);
    lambda += increment;
    p[i] += (w[i] * increment / length) * delta;
  });
}

void compute_constraint_residuals(const Model& model, State& state, const Parallelism& threads) {
  const auto& x = state.positions_m;
  Residuals& r = state.residuals;
  auto distance_residuals = [&](const std::vector<DistanceConstraint>& list, std::vector<double>& out) {
    out.resize(list.size());
    parallel_for(static_cast<std::int64_t>(list.size()), threads, [&](std::int64_t k) {
      const DistanceConstraint& d = list[static_cast<std::size_t>(k)];
      out[static_cast<std::size_t>(k)] =
          (x[static_cast<std::size_t>(d.a)] - x[static_cast<std::size_t>(d.b)]).norm() - d.rest_length_m;
    });
  };
  distance_residuals(model.distances, r.distance_m);
  distance_residuals(model.particle_attachments, r.attachment_m);
  compute_bending_residuals(model, x, r.bending_rad, threads);
  r.frame_attachment_m.resize(model.frame_attachments.size());
  for (std::size_t k = 0; k < model.frame_attachments.size(); ++k) {
    const FrameAttachment& fa = model.frame_attachments[k];
    r.frame_attachment_m[k] = (x[static_cast<std::size_t>(fa.particle)] -
                               state.frame_poses[static_cast<std::size_t>(fa.frame)].apply(fa.local_offset_m))
                                  .norm();
  }
}
}  // namespace eti::sim::detail
