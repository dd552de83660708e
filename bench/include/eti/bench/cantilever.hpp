#pragma once
// Problem 2, the cantilever ribbon with stretch + bending.
#include "eti/bench/problem.hpp"

namespace eti::bench {
struct CantileverResult {
  double deflection_m = 0.0;   // mean tip deflection (static equilibrium of the oscillation)
  double frequency_Hz = 0.0;   // from up-crossings of the mean
  double damping_ratio = 0.0;  // numerical damping from the log decrement
  double ms_per_frame = 0.0;
};
CantileverResult run_cantilever(const SolverPoint& point);
double cantilever_length_m();
double cantilever_load_N_per_m();
double cantilever_nominal_ei();
/// EI of the discrete ribbon from a converged (n = 128, k = 8, XPBD) static deflection; computed once.
double cantilever_calibrated_ei();
double cantilever_analytic_frequency_Hz(double ei);
Problem cantilever_problem();
}  // namespace eti::bench
