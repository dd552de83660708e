// Problem 1: a hanging chain (tube) of compliant links with a tip mass. Static: started at the analytic equilibrium,
// the XPBD multiplier lambda / h^2 of each link must equal the weight below it and each link must stretch by
// alpha * T. Dynamic: released horizontally, the tip position at 0.5 s is compared with a 1000-substep XPBD run.
#include "eti/bench/chain.hpp"

#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <optional>

#include "eti/bench/problem.hpp"
#include "eti/bench/run.hpp"

namespace eti::bench {
using namespace eti::sim;

namespace {
Stiffness link_stiffness(const ChainSpec& spec, const SolverPoint& point) {
  if (point.method == Method::xpbd) return Stiffness::xpbd(spec.compliance_m_per_N);
  // Calibrated on an interior link at n = k = 1 (see pbd_equivalent_stiffness).
  return Stiffness::pbd(pbd_equivalent_stiffness(spec.compliance_m_per_N, 2.0 / spec.particle_mass_kg, frame_dt_s));
}

double tip_mass(const ChainSpec& spec) { return spec.particle_mass_kg * spec.tip_mass_ratio; }

/// Tension of link i (between particles i and i+1, particle 0 pinned at the top): the weight of everything below.
double analytic_tension(const ChainSpec& spec, int link, double g) {
  const int below = spec.links - link - 1;  // ordinary particles below the link's lower end, excluding the tip
  return g * (tip_mass(spec) + spec.particle_mass_kg * below);
}

Model build_chain(const ChainSpec& spec, const SolverPoint& point, bool hanging, std::vector<double>* rest_tensions) {
  ModelBuilder builder;
  apply_point(builder, point);
  builder.settings().gravity_m_per_s2 = {0.0, -spec.gravity_m_per_s2, 0.0};
  const Stiffness stiffness = link_stiffness(spec, point);
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::int32_t previous = builder.add_particle(position, 0.0);
  for (int link = 0; link < spec.links; ++link) {
    const double tension = analytic_tension(spec, link, spec.gravity_m_per_s2);
    if (rest_tensions) rest_tensions->push_back(tension);
    // Hanging: start at the analytic equilibrium (each link stretched by alpha * T); horizontal: at rest length.
    if (hanging)
      position.y() -= spec.link_length_m + spec.compliance_m_per_N * tension;
    else
      position.x() += spec.link_length_m;
    const double mass = link + 1 == spec.links ? tip_mass(spec) : spec.particle_mass_kg;
    const std::int32_t next = builder.add_particle(position, mass);
    builder.add_distance(previous, next, stiffness, stiffness, spec.link_length_m);
    previous = next;
  }
  return builder.build();
}

Eigen::Vector3d tip_at_half_second(const ChainSpec& spec, const SolverPoint& point, double* ms_per_frame) {
  const Model model = build_chain(spec, point, false, nullptr);
  State state = initial_state(model);
  const double ms = run_frames(model, state, 30, point, "chain (dynamic)");
  if (ms_per_frame) *ms_per_frame = ms;
  return state.positions_m.back();
}
}  // namespace

ChainStatic chain_static(const ChainSpec& spec, const SolverPoint& point, int frames) {
  std::vector<double> tensions;
  const Model model = build_chain(spec, point, true, &tensions);
  State state = initial_state(model);
  ChainStatic out;
  const double h = model.substep_dt_s();
  // The static tension is the time average of lambda / h^2 over the second half of the run: the chain, under-
  // converged at low n*k, oscillates about its discrete equilibrium, and momentum balance makes the mean force of
  // every link equal the weight below it only when the multipliers are the true constraint forces.
  std::vector<double> mean_force(model.distances.size(), 0.0);
  const int first_averaged = frames / 2;
  double total_ms = 0.0;
  for (int f = 0; f < frames; ++f) {
    total_ms += run_frames(model, state, 1, point, "chain (static)");
    if (f >= first_averaged)
      for (std::size_t c = 0; c < mean_force.size(); ++c)
        mean_force[c] += std::abs(state.distance_lambdas[c]) / (h * h) / (frames - first_averaged);
  }
  out.ms_per_frame = total_ms / std::max(frames, 1);
  for (std::size_t c = 0; c < model.distances.size(); ++c) {
    const double force = std::abs(state.distance_lambdas[c]) / (h * h);
    out.max_instant_tension_error =
        std::max(out.max_instant_tension_error, std::abs(force - tensions[c]) / tensions[c]);
    out.max_tension_error = std::max(out.max_tension_error, std::abs(mean_force[c] - tensions[c]) / tensions[c]);
    const double expected_stretch = spec.compliance_m_per_N * tensions[c];
    out.max_stretch_error = std::max(out.max_stretch_error,
                                     std::abs(state.residuals.distance_m[c] - expected_stretch) / spec.link_length_m);
    out.max_abs_c_over_l = std::max(out.max_abs_c_over_l, std::abs(state.residuals.distance_m[c]) / spec.link_length_m);
  }
  out.top_tension_N = mean_force.front();
  out.analytic_top_tension_N = tensions.front();
  return out;
}

Problem chain_problem(const ChainSpec& spec) {
  Problem problem;
  problem.id = fmt::format("chain_1to{}", static_cast<int>(spec.tip_mass_ratio));
  problem.title = fmt::format("hanging chain, {} links, tip mass 1:{}", spec.links, spec.tip_mass_ratio);
  problem.error_name = "tip position error at 0.5 s / chain length";
  // The 1000-substep reference is computed once and shared by all points (the sweep may call from one thread only).
  auto reference = std::make_shared<std::optional<Eigen::Vector3d>>();
  problem.run = [spec, reference](const SolverPoint& point) {
    if (!*reference) {
      SolverPoint fine;
      fine.substeps = 1000;
      fine.threads = point.threads;
      *reference = tip_at_half_second(spec, fine, nullptr);
    }
    PointResult result;
    const Eigen::Vector3d tip = tip_at_half_second(spec, point, &result.ms_per_frame);
    result.error = (tip - **reference).norm() / (spec.links * spec.link_length_m);
    const ChainStatic statics = chain_static(spec, point, 60);
    if (point.method == Method::xpbd) {
      result.figures["tension_error_mean"] = statics.max_tension_error;
      result.figures["tension_error_instant"] = statics.max_instant_tension_error;
    }
    result.figures["stretch_error"] = statics.max_stretch_error;
    result.figures["max_abs_C_over_L"] = statics.max_abs_c_over_l;
    return result;
  };
  return problem;
}
}  // namespace eti::bench
