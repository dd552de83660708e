#include "eti/bench/precision.hpp"

#include <cmath>
#include <vector>

#include "eti/bench/problem.hpp"

namespace eti::bench {
template <typename Real>
PrecisionResult chain_solver(int links, int substeps, double compliance, int frames) {
  const Real h = static_cast<Real>(frame_dt_s / substeps);
  const Real g = static_cast<Real>(9.81);
  const Real mass = static_cast<Real>(0.005);
  const Real length = static_cast<Real>(0.025);
  const Real alpha_tilde = static_cast<Real>(compliance) / (h * h);
  const std::size_t n = static_cast<std::size_t>(links) + 1;
  // Vertical chain only (y); particle 0 pinned at y = 0, started at its analytic equilibrium.
  std::vector<Real> y(n), v(n, Real(0)), predicted(n), lambda(static_cast<std::size_t>(links));
  std::vector<Real> w(n, Real(1) / mass);
  w[0] = Real(0);
  y[0] = Real(0);
  for (std::size_t i = 1; i < n; ++i) {
    const double tension = 9.81 * 0.005 * static_cast<double>(n - i);
    y[i] = static_cast<Real>(static_cast<double>(y[i - 1]) - 0.025 - compliance * tension);
  }
  for (int f = 0; f < frames; ++f)
    for (int s = 0; s < substeps; ++s) {
      for (std::size_t i = 0; i < n; ++i) {
        if (w[i] > Real(0)) v[i] -= g * h;
        predicted[i] = y[i] + v[i] * h;
      }
      for (std::size_t c = 0; c < lambda.size(); ++c) lambda[c] = Real(0);
      for (std::size_t c = 0; c < lambda.size(); ++c) {  // one Gauss-Seidel sweep, top to bottom
        const Real d = predicted[c] - predicted[c + 1];  // > 0: particle c is above c + 1
        const Real constraint = d - length;
        const Real delta = (-constraint - alpha_tilde * lambda[c]) / (w[c] + w[c + 1] + alpha_tilde);
        lambda[c] += delta;
        predicted[c] += w[c] * delta;
        predicted[c + 1] -= w[c + 1] * delta;
      }
      for (std::size_t i = 0; i < n; ++i) {
        v[i] = (predicted[i] - y[i]) / h;
        y[i] = predicted[i];
      }
    }
  PrecisionResult out;
  const double weight = 9.81 * 0.005 * links;
  const double force = std::abs(static_cast<double>(lambda[0])) / (static_cast<double>(h) * static_cast<double>(h));
  out.tension_error = std::abs(force - weight) / weight;

  // Free particle: semi-implicit Euler from y = 0.5 m for 0.5 s (30 frames).
  Real py = Real(0.5), pv = Real(0);
  const int steps = 30 * substeps;
  for (int s = 0; s < steps; ++s) {
    pv -= g * h;
    py += pv * h;
  }
  const double hd = frame_dt_s / substeps;
  const double exact = 9.81 * hd * hd * steps * (steps + 1.0) / 2.0;
  out.fall_m = 0.5 - static_cast<double>(py);
  out.fall_error = std::abs(out.fall_m - exact) / exact;
  return out;
}

template PrecisionResult chain_solver<float>(int, int, double, int);
template PrecisionResult chain_solver<double>(int, int, double, int);
}  // namespace eti::bench
