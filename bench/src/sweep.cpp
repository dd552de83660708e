#include "eti/bench/sweep.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"

namespace eti::bench {

std::vector<SolverPoint> sweep_points(const Problem& problem, const SweepOptions& options) {
  std::vector<SolverPoint> points;
  std::vector<Method> methods{Method::xpbd};
  if (problem.has_pbd_variant) methods.push_back(Method::pbd);
  for (const Method method : methods) {
    for (int n = 1; n <= options.max_substeps; n *= 2) points.push_back({n, 1, method, options.threads});
    for (int k = 2; k <= options.max_iterations; k *= 2) points.push_back({1, k, method, options.threads});
  }
  return points;
}

SweepResult run_sweep(const Problem& problem, const SweepOptions& options) {
  if (options.runs < 1) throw Error("bench accuracy: --runs must be >= 1");
  if (options.max_substeps < 1 || options.max_iterations < 1)
    throw Error("bench accuracy: --max-substeps and --max-iterations must be >= 1");
  SweepResult result{problem, {}};
  for (const SolverPoint& point : sweep_points(problem, options)) {
    SweepPoint out;
    out.point = point;
    out.family = point.iterations > 1 ? "iterations" : (point.substeps > 1 ? "substeps" : "both");
    out.sweeps = point.substeps * point.iterations;
    std::vector<double> times;
    for (int r = 0; r < options.runs; ++r) {
      const PointResult run = problem.run(point);
      times.push_back(run.ms_per_frame);
      if (r == 0) {
        out.error = run.error;
        out.figures = run.figures;
      }
    }
    std::sort(times.begin(), times.end());
    out.median_ms_per_frame = times[times.size() / 2];
    result.points.push_back(std::move(out));
  }
  mark_pareto(result.points);
  return result;
}

void mark_pareto(std::vector<SweepPoint>& points) {
  for (auto& p : points) {
    p.pareto = true;
    for (const auto& q : points) {
      if (&p == &q || q.point.method != p.point.method) continue;
      const bool no_worse = q.error <= p.error && q.median_ms_per_frame <= p.median_ms_per_frame;
      const bool better = q.error < p.error || q.median_ms_per_frame < p.median_ms_per_frame;
      if (no_worse && better) {
        p.pareto = false;
        break;
      }
    }
  }
}

namespace {
/// The substep curve's error at time `ms`, log-log interpolated; NaN outside the curve's time range.
double substep_error_at(const std::vector<const SweepPoint*>& curve, double ms) {
  for (std::size_t i = 1; i < curve.size(); ++i) {
    const double t0 = curve[i - 1]->median_ms_per_frame, t1 = curve[i]->median_ms_per_frame;
    if ((ms - t0) * (ms - t1) > 0.0) continue;
    const double e0 = std::max(curve[i - 1]->error, 1e-300), e1 = std::max(curve[i]->error, 1e-300);
    const double f = t1 == t0 ? 0.0 : (std::log(ms) - std::log(t0)) / (std::log(t1) - std::log(t0));
    return std::exp(std::log(e0) + f * (std::log(e1) - std::log(e0)));
  }
  return std::nan("");
}
}  // namespace

double substeps_advantage(const SweepResult& result, Method method) {
  std::vector<const SweepPoint*> substeps;
  for (const auto& p : result.points)
    if (p.point.method == method && p.point.iterations == 1) substeps.push_back(&p);
  std::vector<double> ratios;
  for (const auto& p : result.points) {
    if (p.point.method != method || p.point.iterations == 1) continue;
    const double e = substep_error_at(substeps, p.median_ms_per_frame);
    if (std::isfinite(e) && e > 0.0) ratios.push_back(p.error / e);
  }
  if (ratios.empty()) return std::nan("");
  std::sort(ratios.begin(), ratios.end());
  return ratios[ratios.size() / 2];
}

double substeps_advantage_at_top(const SweepResult& result, Method method, double* at_ms) {
  std::vector<const SweepPoint*> substeps;
  for (const auto& p : result.points)
    if (p.point.method == method && p.point.iterations == 1) substeps.push_back(&p);
  double best_ms = -1.0, ratio = std::nan("");
  for (const auto& p : result.points) {
    if (p.point.method != method || p.point.iterations == 1 || p.median_ms_per_frame <= best_ms) continue;
    const double e = substep_error_at(substeps, p.median_ms_per_frame);
    if (std::isfinite(e) && e > 0.0) {
      best_ms = p.median_ms_per_frame;
      ratio = p.error / e;
    }
  }
  if (at_ms) *at_ms = best_ms;
  return ratio;
}

double substeps_advantage_equal_sweeps(const SweepResult& result, Method method, int* at_sweeps) {
  int best = 0;
  double ratio = std::nan("");
  for (const auto& a : result.points)
    for (const auto& b : result.points)
      if (a.point.method == method && b.point.method == method && a.point.substeps == 1 && a.point.iterations > 1 &&
          b.point.iterations == 1 && b.point.substeps == a.point.iterations && a.sweeps > best && b.error > 0.0) {
        best = a.sweeps;
        ratio = a.error / b.error;
      }
  if (at_sweeps) *at_sweeps = best;
  return ratio;
}

void write_csv(const SweepResult& result, const std::filesystem::path& path) {
  std::set<std::string> names;
  for (const auto& p : result.points)
    for (const auto& [name, value] : p.figures) names.insert(name);
  std::ostringstream out;
  out << "problem,method,family,substeps,iterations,sweeps,threads,error,median_ms_per_frame,pareto";
  for (const auto& name : names) out << ',' << name;
  out << '\n';
  for (const auto& p : result.points) {
    out << fmt::format("{},{},{},{},{},{},{},{:.6e},{:.6f},{}", result.problem.id, method_name(p.point.method),
                       p.family, p.point.substeps, p.point.iterations, p.sweeps, p.point.threads, p.error,
                       p.median_ms_per_frame, p.pareto ? 1 : 0);
    for (const auto& name : names) {
      const auto it = p.figures.find(name);
      out << ',' << (it == p.figures.end() ? std::string() : fmt::format("{:.6e}", it->second));
    }
    out << '\n';
  }
  write_text_atomically(path, out.str());
}
}  // namespace eti::bench
