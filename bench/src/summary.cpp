#include "eti/bench/summary.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <thread>

#include "eti/bench/cantilever.hpp"
#include "eti/bench/chain.hpp"
#include "eti/bench/cloth.hpp"
#include "eti/bench/fluid.hpp"
#include "eti/bench/pendulum.hpp"
#include "eti/bench/soft_block.hpp"

namespace eti::bench {
std::string sweep_markdown(const SweepResult& result) {
  std::string out = fmt::format("### {} (`{}.csv`)\n\nerror: {}\n\n", result.problem.title, result.problem.id,
                                result.problem.error_name);
  out += "| method | n | k | n*k | error | ms/frame | Pareto |\n|---|---|---|---|---|---|---|\n";
  for (const auto& p : result.points)
    out += fmt::format("| {} | {} | {} | {} | {:.3e} | {:.4f} | {} |\n", method_name(p.point.method), p.point.substeps,
                       p.point.iterations, p.sweeps, p.error, p.median_ms_per_frame, p.pareto ? "yes" : "");
  for (const Method method : {Method::xpbd, Method::pbd}) {
    if (method == Method::pbd && !result.problem.has_pbd_variant) continue;
    const double ratio = substeps_advantage(result, method);
    if (std::isfinite(ratio))
      out += fmt::format(
          "\n{}: at equal ms/frame the iteration sweep's error is {:.3g}x the substep sweep's (median over the "
          "iteration points inside the substep curve's time range).\n",
          method_name(method), ratio);
  }
  return out + "\n";
}

std::string side_studies_markdown(int threads, bool quick) {
  std::string out = "## Side studies\n\n";
  SolverPoint base;
  base.threads = threads;

  // Chain: static tension per link setting.
  out += "### Hanging chain: XPBD lambda/h^2 against the weight below each link (static, started at equilibrium)\n\n";
  out +=
      "| tip ratio | n | k | max tension error | top link force N (analytic) | max abs(C - alpha T)/L | max abs(C)/L "
      "|\n"
      "|---|---|---|---|---|---|---|\n";
  for (const double ratio : {1.0, 100.0, 1000.0})
    for (const int n : {1, 4, 20, 64}) {
      ChainSpec spec;
      spec.tip_mass_ratio = ratio;
      SolverPoint p = base;
      p.substeps = n;
      const ChainStatic s = chain_static(spec, p, 60);
      out +=
          fmt::format("| 1:{} | {} | 1 | {:.3e} | {:.4f} ({:.4f}) | {:.3e} | {:.3e} |\n", ratio, n, s.max_tension_error,
                      s.top_tension_N, s.analytic_top_tension_N, s.max_stretch_error, s.max_abs_c_over_l);
    }

  // Cloth: compliance sweep and iteration independence.
  out += "\n### Cloth: RMS error at 1 s against a 512-substep run, compliance 1e-3 .. 0 (n = 8, k = 1, XPBD)\n\n";
  out += "| compliance m/N | RMS / size |\n|---|---|\n";
  for (const double alpha : {1e-3, 1e-4, 1e-5, 1e-6, 0.0}) {
    SolverPoint fine = base;
    fine.substeps = 512;
    const auto reference = run_cloth(fine, alpha, 60, 0.0, nullptr);
    SolverPoint p = base;
    p.substeps = 8;
    out += fmt::format("| {:g} | {:.3e} |\n", alpha,
                       cloth_rms_difference(run_cloth(p, alpha, 60, 0.0, nullptr), reference) / cloth_size_m());
  }
  out += "\n### Cloth: static sag against the iteration count (compliance 1e-3, n = 4, 3 s damped)\n\n";
  out += "| k | XPBD sag mm | PBD sag mm |\n|---|---|---|\n";
  for (const int k : {1, 2, 4, 8, 16, 32}) {
    SolverPoint x = base, p = base;
    x.substeps = p.substeps = 4;
    x.iterations = p.iterations = k;
    p.method = Method::pbd;
    out += fmt::format("| {} | {:.3f} | {:.3f} |\n", k, 1000 * cloth_sag_m(x, 1e-3), 1000 * cloth_sag_m(p, 1e-3));
  }

  // Cantilever calibration.
  const double ei = cantilever_calibrated_ei();
  out += fmt::format(
      "\n### Cantilever calibration\n\nEI of the ribbon from the converged (n=128, k=8) static deflection: {:.4f} N "
      "m^2 "
      "(nominal s/alpha_b of the rung hinges alone: {:.4f}); first mode from EI: {:.4f} Hz.\n\n",
      ei, cantilever_nominal_ei(), cantilever_analytic_frequency_Hz(ei));

  // Spin drift.
  const long spin_steps = quick ? 10000 : 100000;
  out += fmt::format("### Rigid cluster torque-free spin: drift over {} substeps\n\n", spin_steps);
  out += "| n | k | simulated s | abs(dL)/L0 | dE/E0 |\n|---|---|---|---|---|\n";
  for (const int n : {1, 4, 16}) {
    SolverPoint p = base;
    p.substeps = n;
    const SpinResult s = torque_free_spin(p, spin_steps);
    out += fmt::format("| {} | 1 | {:.1f} | {:.3e} | {:.3e} |\n", n, s.simulated_s, s.momentum_drift, s.energy_drift);
  }

  // Dam break points.
  out += "\n### Dam break surge front against Martin & Moyce (1952), fig. 3, n^2 = 2 (n = 4, k = 2)\n\n";
  SolverPoint dam = base;
  dam.substeps = 4;
  dam.iterations = 2;
  const DamBreak d = dam_break(dam);
  out += "| T = t sqrt(2g/a) | Z data | Z sim |\n|---|---|---|\n";
  for (const auto& p : d.points) out += fmt::format("| {:.3f} | {:.3f} | {:.3f} |\n", p.t, p.z_data, p.z_sim);
  out += fmt::format("\nRMS relative error {:.3f}.\n", d.rms_relative_error);

  // Soft block squeeze.
  out += "\n### Soft block: squeeze to 10 % thickness and release\n\n";
  out +=
      "| n | k | held height / rest top | recovery (height / rest) | V/V0 after | finite | engine failure |\n"
      "|---|---|---|---|---|---|---|\n";
  for (const auto& [n, k] : std::vector<std::pair<int, int>>{{1, 1}, {4, 1}, {4, 4}, {16, 1}}) {
    SolverPoint p = base;
    p.substeps = n;
    p.iterations = k;
    const BlockSqueeze s = block_squeeze(p);
    out += fmt::format("| {} | {} | {:.3f} | {:.3f} | {:.3f} | {} | {} |\n", n, k, s.squeezed_height_ratio, s.recovery,
                       s.final_volume_ratio, s.finite ? "yes" : "no", s.failure.empty() ? "-" : s.failure);
  }
  return out;
}

namespace {
const std::string ratio_legend =
    "error(iterations) / error(substeps), above 1: substeps win. median: over the iteration points inside the "
    "substep curve's time range (log-log interpolation); top: at the most expensive such point; equal n*k: (1,k) "
    "against (k,1) at the largest k.\n\n";
}  // namespace

std::string summary_markdown(const std::vector<SweepResult>& results, const SweepOptions& options,
                             const std::string& command, const std::string& side_studies) {
  std::string out = "# eti bench accuracy: error against run time\n\n";
  out += fmt::format(
      "Command: `{}`\n\nFrame dt 1/60 s; substeps n in 1..{} at k = 1, iterations k in 1..{} at n = 1; "
      "median of {} runs; {} thread(s); {} hardware threads on this machine.\n\n",
      command, options.max_substeps, options.max_iterations, options.runs, options.threads,
      std::thread::hardware_concurrency());
  out += "## Substeps against iterations at equal run time\n\n" + ratio_legend +
         "| problem | method | median | top (at ms/frame) | equal n*k (at n*k) |\n|---|---|---|---|---|\n";
  for (const auto& r : results)
    for (const Method method : {Method::xpbd, Method::pbd}) {
      if (method == Method::pbd && !r.problem.has_pbd_variant) continue;
      const double ratio = substeps_advantage(r, method);
      double top_ms = 0.0;
      int sweeps = 0;
      const double top = substeps_advantage_at_top(r, method, &top_ms);
      const double equal = substeps_advantage_equal_sweeps(r, method, &sweeps);
      auto shown = [](double v) { return std::isfinite(v) ? fmt::format("{:.3g}", v) : std::string("n/a"); };
      out += fmt::format("| {} | {} | {} | {} ({:.4f}) | {} ({}) |\n", r.problem.id, method_name(method), shown(ratio),
                         shown(top), top_ms, shown(equal), sweeps);
    }
  out += "\n## Sweeps\n\n";
  for (const auto& r : results) out += sweep_markdown(r);
  return out + side_studies;
}
}  // namespace eti::bench
