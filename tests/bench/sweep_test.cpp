// The sweep's bookkeeping on synthetic points: Pareto front, the substeps-vs-iterations ratios, the CSV.
#include "eti/bench/sweep.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/atomic_file.hpp"
#include "trial_log_fixture.hpp"

namespace eti::bench {
namespace {
SweepPoint point(int n, int k, double error, double ms) {
  SweepPoint p;
  p.point = {n, k, Method::xpbd, 1};
  p.error = error;
  p.median_ms_per_frame = ms;
  p.sweeps = n * k;
  p.family = k > 1 ? "iterations" : (n > 1 ? "substeps" : "both");
  return p;
}

/// Substeps: error 1/n^2 at time n; iterations: error 1/k at time k (both from (1,1) = error 1, 1 ms).
SweepResult synthetic() {
  SweepResult r;
  r.problem.id = "synthetic";
  for (int n = 1; n <= 8; n *= 2) r.points.push_back(point(n, 1, 1.0 / (n * n), n));
  for (int k = 2; k <= 8; k *= 2) r.points.push_back(point(1, k, 1.0 / k, k));
  mark_pareto(r.points);
  return r;
}

TEST(BenchSweep, ParetoFrontKeepsOnlyUndominatedPoints) {
  const SweepResult r = synthetic();
  for (const auto& p : r.points)
    EXPECT_EQ(p.pareto, p.point.iterations == 1) << p.point.substeps << "," << p.point.iterations;
}

TEST(BenchSweep, SubstepAdvantageIsTheErrorRatioAtEqualTime) {
  const SweepResult r = synthetic();
  // At time t the substep error is 1/t^2 and the iteration error 1/t: ratio t; iteration points t = 2, 4, 8.
  EXPECT_NEAR(substeps_advantage(r, Method::xpbd), 4.0, 1e-9);
  double ms = 0.0;
  EXPECT_NEAR(substeps_advantage_at_top(r, Method::xpbd, &ms), 8.0, 1e-9);
  EXPECT_DOUBLE_EQ(ms, 8.0);
  int sweeps = 0;
  EXPECT_NEAR(substeps_advantage_equal_sweeps(r, Method::xpbd, &sweeps), 8.0, 1e-9);
  EXPECT_EQ(sweeps, 8);
  EXPECT_TRUE(std::isnan(substeps_advantage(r, Method::pbd)));  // no PBD points
}

TEST(BenchSweep, CsvHasOneRowPerPointWithTheFigures) {
  SweepResult r = synthetic();
  r.points[0].figures["tension_error"] = 0.5;
  eti::test::TempDir dir;
  write_csv(r, dir / "s.csv");
  const std::string text = read_text_file(dir / "s.csv");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + static_cast<long>(r.points.size()));
  EXPECT_NE(text.find("median_ms_per_frame,pareto,tension_error"), std::string::npos);
  EXPECT_NE(text.find("synthetic,xpbd,both,1,1,1,1,1.000000e+00,1.000000,1,5.000000e-01"), std::string::npos);
}
}  // namespace
}  // namespace eti::bench
