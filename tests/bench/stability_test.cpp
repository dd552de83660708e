// Every stability case passes or stops with a clear engine error; the demonstration rows show what they claim
// (float loses g h^2 at 1000 substeps; double keeps it).
#include "eti/bench/stability.hpp"

#include <gtest/gtest.h>

#include "eti/bench/precision.hpp"

namespace eti::bench {
namespace {

TEST(BenchStability, EveryCasePassesOrFailsWithAClearEngineError) {
  StabilityOptions options;
  options.many_particles = 2000;  // the bench runs 1e6 (13 s at load 9); the same code path
  options.hang_timeout_s = 60.0;
  const auto cases = run_stability(options);
  ASSERT_GE(cases.size(), 20u);
  for (const auto& c : cases) {
    EXPECT_FALSE(c.figure.empty()) << c.name;
    if (!c.demonstration) {
      EXPECT_TRUE(c.passed) << c.name << ": " << c.figure;
    }
    // The pile-up runs to the end: every one of the 2,000 rows stops at the neighbour cap, and says so.
    if (c.name.find("one grid cell") != std::string::npos) {
      EXPECT_EQ(c.figure.rfind("ok finite, 2000 neighbour rows capped at 96 in", 0), 0u) << c.figure;
    }
  }
}

TEST(BenchStability, DoubleIsNeededAtAThousandSubsteps) {
  // h = 1/60000 s: g h^2 = 2.7e-9 m, below float's spacing (6e-8 m) at 0.5 m, so a float chain never feels gravity.
  const PrecisionResult d = chain_solver<double>(20, 1000, 0.0, 30);
  const PrecisionResult f = chain_solver<float>(20, 1000, 0.0, 30);
  EXPECT_LT(d.tension_error, 1e-3);
  EXPECT_LT(d.fall_error, 1e-9);
  EXPECT_GT(f.tension_error, 0.1);
  EXPECT_GT(f.fall_error, 1e-4);
  // At 10 substeps float is still adequate, which is why only the stiff settings decide it.
  EXPECT_LT(chain_solver<float>(20, 10, 0.0, 30).fall_error, 1e-4);
}
}  // namespace
}  // namespace eti::bench
