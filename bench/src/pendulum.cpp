// Problem 5: a rigid single-cluster body. (a) A cube hung by a corner-free pivot (a rigid frame attachment on the
// centre of its top face) swings as a physical pendulum: period against 2 pi sqrt(I / (m g d)) with the finite-
// amplitude correction. (b) Torque-free spin (no gravity, no pivot): drift of angular momentum and kinetic energy.
#include "eti/bench/pendulum.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "eti/bench/run.hpp"
#include "eti/common/error.hpp"

namespace eti::bench {
using namespace eti::sim;

namespace {
constexpr int cube_n = 3;
constexpr double spacing_m = 0.02;
constexpr double particle_mass_kg = 0.01;

std::vector<Eigen::Vector3d> cube_points() {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < cube_n; ++k)
    for (int j = 0; j < cube_n; ++j)
      for (int i = 0; i < cube_n; ++i) points.push_back(spacing_m * Eigen::Vector3d(i - 1, j - 1, k - 1));
  return points;
}
}  // namespace

PendulumResult pendulum_period(const SolverPoint& point, double amplitude_rad, double duration_s) {
  ModelBuilder builder;
  apply_point(builder, point);
  // Pivot at the centre of the top face, the body hanging below it, tilted by the amplitude about z.
  const Eigen::Vector3d pivot(0.0, spacing_m, 0.0);
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(amplitude_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<std::int32_t> members;
  double inertia = 0.0;  // about the z axis through the pivot
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::int32_t pivot_particle = -1;
  for (const Eigen::Vector3d& p : cube_points()) {
    const Eigen::Vector3d r = p - pivot;
    inertia += particle_mass_kg * (r.x() * r.x() + r.y() * r.y());
    centre += p;
    const std::int32_t id = builder.add_particle(tilt * r, particle_mass_kg);
    if (r.norm() < 1e-12) pivot_particle = id;
    members.push_back(id);
  }
  const double mass = particle_mass_kg * static_cast<double>(members.size());
  const double d = (centre / static_cast<double>(members.size()) - pivot).norm();
  builder.add_cluster(members, 1.0);
  const std::int32_t world = builder.add_frame(Pose::identity());
  const Stiffness pin = point.method == Method::xpbd ? Stiffness::rigid() : Stiffness::pbd(1.0);
  builder.add_frame_attachment(pivot_particle, world, pin);
  const Model model = builder.build();
  State state = initial_state(model);

  const double g = std::abs(model.settings.gravity_m_per_s2.y());
  PendulumResult out;
  const double theta2 = amplitude_rad * amplitude_rad;
  out.analytic_period_s = 2.0 * std::numbers::pi * std::sqrt(inertia / (mass * g * d)) *
                          (1.0 + theta2 / 16.0 + 11.0 * theta2 * theta2 / 3072.0);
  // Period from the upward zero crossings of the body's angle (x of the centre of mass), linearly interpolated.
  auto angle = [&] {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : state.positions_m) c += p;
    c /= static_cast<double>(state.positions_m.size());
    return std::atan2(c.x(), -c.y());
  };
  std::vector<double> crossings;
  double previous = angle();
  double total_ms = 0.0;
  const int frames = static_cast<int>(std::lround(duration_s / frame_dt_s));
  for (int f = 0; f < frames; ++f) {
    total_ms += run_frames(model, state, 1, point, "pendulum");
    const double now = angle();
    if (previous < 0.0 && now >= 0.0) crossings.push_back(state.time_s - frame_dt_s * now / (now - previous));
    previous = now;
  }
  out.ms_per_frame = total_ms / frames;
  if (crossings.size() >= 2)
    out.period_s = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  out.period_error = crossings.size() >= 2 ? std::abs(out.period_s - out.analytic_period_s) / out.analytic_period_s
                                           : 1.0;  // it did not swing at all
  out.amplitude_end_rad = 0.0;
  return out;
}

SpinResult torque_free_spin(const SolverPoint& point, long substeps_total) {
  ModelBuilder builder;
  apply_point(builder, point);
  builder.settings().gravity_m_per_s2.setZero();
  // A 3 x 3 x 3 lattice stretched along x (unequal principal moments) spinning about a tilted axis.
  const Eigen::Vector3d omega(0.5, 3.0, 0.8);
  std::vector<std::int32_t> members;
  for (const Eigen::Vector3d& p : cube_points()) {
    const Eigen::Vector3d q(2.0 * p.x(), p.y(), 0.7 * p.z());
    members.push_back(builder.add_particle(q, particle_mass_kg, {}, omega.cross(q)));
  }
  builder.add_cluster(members, 1.0);
  const Model model = builder.build();
  State state = initial_state(model);
  auto momentum = [&] {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : state.positions_m) c += p;
    c /= static_cast<double>(state.positions_m.size());
    Eigen::Vector3d l = Eigen::Vector3d::Zero();
    double energy = 0.0;
    for (std::size_t i = 0; i < state.positions_m.size(); ++i) {
      l += particle_mass_kg * (state.positions_m[i] - c).cross(state.velocities_m_per_s[i]);
      energy += 0.5 * particle_mass_kg * state.velocities_m_per_s[i].squaredNorm();
    }
    return std::pair{l, energy};
  };
  const auto [l0, e0] = momentum();
  const int frames = static_cast<int>(std::max<long>(1, substeps_total / point.substeps));
  SpinResult out;
  out.ms_per_frame = run_frames(model, state, frames, point, "torque-free spin");
  const auto [l1, e1] = momentum();
  out.substeps_run = static_cast<long>(frames) * point.substeps;
  out.simulated_s = state.time_s;
  out.momentum_drift = (l1 - l0).norm() / l0.norm();
  out.energy_drift = (e1 - e0) / e0;
  return out;
}

Problem pendulum_problem() {
  Problem problem;
  problem.id = "pendulum";
  problem.title = "rigid cluster physical pendulum (5 deg), period";
  problem.error_name = "relative period error";
  problem.has_pbd_variant = false;  // one shape-matching cluster (alpha = 1) and a rigid pin: no compliance to vary
  problem.run = [](const SolverPoint& point) {
    const PendulumResult r = pendulum_period(point, 5.0 * std::numbers::pi / 180.0, 3.0);
    PointResult result;
    result.error = r.period_error;
    result.ms_per_frame = r.ms_per_frame;
    result.figures["period_s"] = r.period_s;
    result.figures["analytic_period_s"] = r.analytic_period_s;
    return result;
  };
  return problem;
}
}  // namespace eti::bench
