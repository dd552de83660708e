#pragma once
// Problem 5, the rigid single-cluster body: physical pendulum period and torque-free spin drift.
#include "eti/bench/problem.hpp"

namespace eti::bench {
struct PendulumResult {
  double period_s = 0.0;
  double analytic_period_s = 0.0;
  double period_error = 0.0;  // |T - T_analytic| / T_analytic
  double amplitude_end_rad = 0.0;
  double ms_per_frame = 0.0;
};
PendulumResult pendulum_period(const SolverPoint& point, double amplitude_rad, double duration_s);

struct SpinResult {
  double momentum_drift = 0.0;  // |L_end - L_0| / |L_0|
  double energy_drift = 0.0;    // (E_end - E_0) / E_0, kinetic
  long substeps_run = 0;
  double simulated_s = 0.0;
  double ms_per_frame = 0.0;
};
/// Runs about `substeps_total` substeps (whole frames) of a spinning rigid cluster without gravity.
SpinResult torque_free_spin(const SolverPoint& point, long substeps_total);

Problem pendulum_problem();
}  // namespace eti::bench
