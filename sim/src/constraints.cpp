// Frame attachments (a coloured Gauss-Seidel projection with PBD stiffness or XPBD compliance, Macklin et al. 2016),
// the dihedral angle the bending residuals use, and the constraint residuals.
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

}  // namespace

double wrap_angle(double angle) {
  constexpr double pi = std::numbers::pi;
  if (angle > pi) return angle - 2.0 * pi;
  if (angle <= -pi) return angle + 2.0 * pi;
  return angle;
}

double dihedral_angle(const Eigen::Vector3d& wing_a, const Eigen::Vector3d& wing_b, const Eigen::Vector3d& edge_a,
                      const Eigen::Vector3d& edge_b) {
  // The angle alone, without the gradients the projection needs (the per-frame residuals of every bending row were
  // a fifth of the cloth's step with them).
  const Eigen::Vector3d e = edge_b - edge_a;
  const double e_length = e.norm();
  const Eigen::Vector3d n1 = (wing_a - edge_a).cross(wing_a - edge_b);
  const Eigen::Vector3d n2 = (wing_b - edge_b).cross(wing_b - edge_a);
  if (e_length < 1e-12 || n1.squaredNorm() < 1e-24 || n2.squaredNorm() < 1e-24) return 0.0;
  const double inverse_e = 1.0 / e_length;
  return fast_atan2(n1.cross(n2).dot(e) * inverse_e, n1.dot(n2));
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

void compute_constraint_residuals(const Model& model, State& state, const Parallelism& threads,
                                  BendingKernel bending_kernel) {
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
  compute_bending_residuals(model, x, r.bending_rad, threads, bending_kernel);
  r.frame_attachment_m.resize(model.frame_attachments.size());
  for (std::size_t k = 0; k < model.frame_attachments.size(); ++k) {
    const FrameAttachment& fa = model.frame_attachments[k];
    r.frame_attachment_m[k] = (x[static_cast<std::size_t>(fa.particle)] -
                               state.frame_poses[static_cast<std::size_t>(fa.frame)].apply(fa.local_offset_m))
                                  .norm();
  }
}
}  // namespace eti::sim::detail
