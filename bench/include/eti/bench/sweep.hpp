#pragma once
// The sweeps of issue 4 over one problem: substeps n in {1, 2, 4, ...} at 1 iteration, iterations k in {1, 2, 4, ...}
// at 1 substep, for XPBD and (where it exists) classic PBD, each point timed `runs` times (median ms/frame).
#include <filesystem>
#include <string>
#include <vector>

#include "eti/bench/problem.hpp"

namespace eti::bench {
struct SweepOptions {
  int max_substeps = 32;
  int max_iterations = 32;
  int runs = 3;
  int threads = 1;
};

struct SweepPoint {
  SolverPoint point;
  std::string family;  // "substeps" or "iterations"
  double error = 0.0;
  double median_ms_per_frame = 0.0;
  int sweeps = 0;  // n * k solver sweeps per frame
  bool pareto = false;
  std::map<std::string, double> figures;
};

struct SweepResult {
  Problem problem;
  std::vector<SweepPoint> points;
};

/// The (n, k) points: (1,1), (2,1), ..., (max_n,1), (1,2), ..., (1,max_k); both methods when the problem has two.
std::vector<SolverPoint> sweep_points(const Problem& problem, const SweepOptions& options);
SweepResult run_sweep(const Problem& problem, const SweepOptions& options);

/// Marks the points no other point beats in both error and time (per method).
void mark_pareto(std::vector<SweepPoint>& points);

/// Substeps vs iterations at equal run time: for each iteration point (1,k) the error of the substep curve
/// interpolated (log-log) at the same ms/frame; returns the median ratio error(iterations) / error(substeps).
double substeps_advantage(const SweepResult& result, Method method);

/// The same ratio at the most expensive iteration point that the substep curve's time range still covers (the
/// regime where the choice matters); NaN without overlap. `at_ms` receives that point's ms/frame.
double substeps_advantage_at_top(const SweepResult& result, Method method, double* at_ms = nullptr);

/// error(1, k) / error(k, 1) at the largest k both sweeps reached: the ratio at equal solver sweeps n*k.
double substeps_advantage_equal_sweeps(const SweepResult& result, Method method, int* at_sweeps = nullptr);

void write_csv(const SweepResult& result, const std::filesystem::path& path);
void write_plot(const SweepResult& result, const std::filesystem::path& path);
}  // namespace eti::bench
