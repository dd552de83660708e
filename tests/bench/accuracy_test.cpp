// The fast subset of `eti bench accuracy`: each problem at one setting with a bound from the issue, plus the sweep
// machinery (Pareto front, substeps-vs-iterations ratio, CSV) on synthetic points.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "eti/bench/chain.hpp"
#include "eti/bench/fluid.hpp"
#include "eti/bench/pendulum.hpp"
#include "eti/bench/sweep.hpp"
#include "trial_log_fixture.hpp"

namespace eti::bench {
namespace {

SolverPoint at(int n, int k, Method method = Method::xpbd) { return {n, k, method, 1}; }

TEST(BenchAccuracy, XpbdChainTensionWithinOnePercentAt20Substeps) {
  ChainSpec spec;  // 20 links, tip mass 1:1
  const ChainStatic s = chain_static(spec, at(20, 1), 60);
  EXPECT_LT(s.max_tension_error, 0.01);
  EXPECT_NEAR(s.top_tension_N, s.analytic_top_tension_N, 0.01 * s.analytic_top_tension_N);
}

TEST(BenchAccuracy, ChainTensionErrorShrinksWithSubsteps) {
  ChainSpec spec;
  const double coarse = chain_static(spec, at(2, 1), 60).max_tension_error;
  const double fine = chain_static(spec, at(20, 1), 60).max_tension_error;
  EXPECT_GT(coarse, 0.1);  // 2 substeps x 1 iteration: about 22 % (the chain is far from converged)
  EXPECT_LT(fine, 0.1 * coarse);
}

TEST(BenchAccuracy, XpbdLinkHoldsThePhysicalStretchWhilePbdDependsOnItsCalibration) {
  // One compliant link under a mass, started at its analytic stretch alpha m g: XPBD stays there; classic PBD with
  // k calibrated for an interior link (w = 2/m) settles where (1 - k) (C + g h^2) = C, i.e. at alpha m g / 2.
  ChainSpec spec;
  spec.links = 1;
  spec.compliance_m_per_N = 1e-2;
  const double stretch = spec.compliance_m_per_N * spec.particle_mass_kg * spec.gravity_m_per_s2;
  const ChainStatic x = chain_static(spec, at(1, 1, Method::xpbd), 120);
  const ChainStatic p = chain_static(spec, at(1, 1, Method::pbd), 120);
  EXPECT_NEAR(x.max_abs_c_over_l * spec.link_length_m, stretch, 1e-9 * stretch);
  EXPECT_NEAR(x.top_tension_N, spec.particle_mass_kg * spec.gravity_m_per_s2, 1e-9);
  EXPECT_NEAR(p.max_abs_c_over_l * spec.link_length_m, 0.5 * stretch, 1e-3 * stretch);
}

TEST(BenchAccuracy, PendulumPeriodWithinOnePercent) {
  const PendulumResult r = pendulum_period(at(8, 1), 5.0 * std::numbers::pi / 180.0, 3.0);
  EXPECT_LT(r.period_error, 0.01);  // measured 0.55 % (T = 0.4359 s against 0.4336 s)
  EXPECT_GT(r.period_s, 0.1);
}

TEST(BenchAccuracy, HydrostaticColumnDensityWithinOnePercent) {
  const Hydrostatic h = hydrostatic_column(at(4, 2), 120);
  EXPECT_LT(std::abs(h.interior_density_error), 0.01);
  EXPECT_LT(h.max_compression, 0.10);  // worst single particle (surface layers ripple)
  // Incompressible: the lowest quarter and the upper half both at rest density (measured 0.9996 / 1.0046; before the
  // tensile push was made per substep, 1.0037 / 1.0027: the depth gradient PBF shows is its residual, not pressure).
  EXPECT_NEAR(h.lower_density_ratio, 1.0, 0.01);
  EXPECT_NEAR(h.upper_density_ratio, 1.0, 0.01);
}

// The artificial pressure is a per-substep push (FluidSettings::tensile_reference_substep_s): finer substeps must not
// expand the fluid. Before it was, the interior density fell 14.5 % at n = 32 and 36 % at n = 64, and the dam-break
// front ran 87 % (RMS) ahead of the data at n = 32.
TEST(BenchAccuracy, PbfStaysAccurateAsSubstepsGrow) {
  for (const int n : {8, 32, 64}) {
    SCOPED_TRACE(n);
    const Hydrostatic h = hydrostatic_column(at(n, 1), 120);
    EXPECT_LT(std::abs(h.interior_density_error), 0.005);  // measured 0.09 / 0.14 / 0.11 %
    EXPECT_NEAR(h.column_height_m, 0.22, 0.01);            // measured 0.219 / 0.227 / 0.221 m (12 layers of 2 cm)
  }
  for (const int n : {8, 32}) {
    SCOPED_TRACE(n);
    EXPECT_LT(dam_break(at(n, 1)).rms_relative_error, 0.12);  // measured 8.9 / 9.4 % against Martin & Moyce
  }
  EXPECT_LT(dam_break(at(16, 2)).rms_relative_error, 0.12) << "per substep, not per iteration";  // measured 9.5 %
}
}  // namespace
}  // namespace eti::bench
