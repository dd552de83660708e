// The virtual coupling of eq. 3.1 (rigid_force_N) is a passive spring-damper: a point-mass proxy driven by -f and a
// device that renders f never create energy between them, and a free proxy rings down as the analytic damped
// oscillator does.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "eti/interaction/haptic_force.hpp"

namespace ei = eti::interaction;

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

struct PointProxy {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
};

// The HIP of a hand pressing into a wall (the plane z = 0, free space z > 0) and pulling out again, 2 Hz from
// 3 mm inside to 7 mm outside, while sliding 3 mm to and fro along it at 0.7 Hz.
Eigen::Vector3d hip_position_m(double t_s) {
  return {0.003 * std::sin(kTwoPi * 0.7 * t_s), 0.0, 0.002 - 0.005 * std::sin(kTwoPi * 2.0 * t_s)};
}
Eigen::Vector3d hip_velocity_m_per_s(double t_s) {
  return {0.003 * kTwoPi * 0.7 * std::cos(kTwoPi * 0.7 * t_s), 0.0,
          -0.005 * kTwoPi * 2.0 * std::cos(kTwoPi * 2.0 * t_s)};
}

struct EnergyTrace {
  double max_rise_J = 0.0;         // largest D(t2) - D(t1) over t1 < t2, D = V + T - W
  double max_stored_J = 0.0;       // largest V + T seen
  double wall_contact_s = 0.0;     // time the proxy spent on the wall
  double max_penetration_m = 0.0;  // deepest the HIP went past the proxy into the wall
};

// Symplectic Euler at `step_s`: the proxy (mass `mass_kg`) feels -f; the wall is rigid and inelastic (position
// projected out, inward velocity removed), so it can only take energy away. W is the work the device does on the
// coupling, the integral of -f . v_HIP, by the trapezoidal rule.
EnergyTrace run_proxy_against_wall(const ei::RigidForceGains& gains, double mass_kg, double duration_s, double step_s) {
  PointProxy proxy;
  proxy.position_m = hip_position_m(0.0);
  proxy.position_m.z() = std::max(0.0, proxy.position_m.z());
  auto force_on_device_N = [&](double t_s) {
    return ei::rigid_force_N(gains, proxy.position_m, hip_position_m(t_s), proxy.velocity_m_per_s,
                             hip_velocity_m_per_s(t_s));
  };
  auto stored_J = [&](double t_s) {
    const Eigen::Vector3d stretch_m = proxy.position_m - hip_position_m(t_s);
    return 0.5 * gains.stiffness_N_per_m * stretch_m.squaredNorm() +
           0.5 * mass_kg * proxy.velocity_m_per_s.squaredNorm();
  };
  EnergyTrace trace;
  double device_work_J = 0.0;
  double lowest_balance_J = stored_J(0.0);
  const auto steps = static_cast<long>(std::llround(duration_s / step_s));
  for (long k = 0; k < steps; ++k) {
    const double t_s = static_cast<double>(k) * step_s;
    const Eigen::Vector3d f_start_N = force_on_device_N(t_s);
    proxy.velocity_m_per_s -= step_s / mass_kg * f_start_N;
    proxy.position_m += step_s * proxy.velocity_m_per_s;
    if (proxy.position_m.z() < 0.0) {
      proxy.position_m.z() = 0.0;
      proxy.velocity_m_per_s.z() = std::max(0.0, proxy.velocity_m_per_s.z());
    }
    if (proxy.position_m.z() == 0.0) trace.wall_contact_s += step_s;
    const double t_end_s = t_s + step_s;
    const Eigen::Vector3d f_end_N = force_on_device_N(t_end_s);
    device_work_J -=
        0.5 * step_s * (f_start_N.dot(hip_velocity_m_per_s(t_s)) + f_end_N.dot(hip_velocity_m_per_s(t_end_s)));
    const double stored = stored_J(t_end_s);
    const double balance_J = stored - device_work_J;
    trace.max_rise_J = std::max(trace.max_rise_J, balance_J - lowest_balance_J);
    lowest_balance_J = std::min(lowest_balance_J, balance_J);
    trace.max_stored_J = std::max(trace.max_stored_J, stored);
    trace.max_penetration_m = std::max(trace.max_penetration_m, proxy.position_m.z() - hip_position_m(t_end_s).z());
  }
  return trace;
}
}  // namespace

TEST(CouplingPassivity, ProxyHeldOnAWallByAMovingDeviceNeverGainsEnergy) {
  // The haptic loop's gains on the rigid layer's proxy mass, and a heavier damper (stronger check of its sign).
  for (const ei::RigidForceGains gains : {ei::RigidForceGains{}, ei::RigidForceGains{300.0, 5.0}}) {
    const EnergyTrace trace = run_proxy_against_wall(gains, 0.1, 20.0, 1e-5);  // 40 presses
    // The device really held the proxy on the wall and loaded the spring.
    EXPECT_GT(trace.wall_contact_s, 5.0);
    EXPECT_NEAR(trace.max_penetration_m, 0.003, 2e-4);
    EXPECT_GT(trace.max_stored_J, 1e-3);  // k_s (3 mm)^2 / 2 = 1.35 mJ
    std::printf("k_d %.1f N s/m: V + T - W rose by at most %.3g J, %.3g of the largest stored energy %.4g J\n",
                gains.damping_N_s_per_m, trace.max_rise_J, trace.max_rise_J / trace.max_stored_J, trace.max_stored_J);
    // V + T - W never rises by more than the integrator's error: 1e-5 of the largest stored energy.
    EXPECT_LT(trace.max_rise_J, 1e-5 * trace.max_stored_J) << "k_d " << gains.damping_N_s_per_m;
  }
}

TEST(CouplingPassivity, FreeProxyRingsDownAsTheDampedOscillator) {
  // HIP still at the origin, proxy released 2 mm away at rest: m x'' = -k_s x - k_d x', x(0) = x0, x'(0) = 0, so
  // x(t) = x0 exp(-zeta w t) (cos(w_d t) + zeta w / w_d sin(w_d t)), w^2 = k_s / m, zeta = k_d / (2 m w).
  const ei::RigidForceGains gains{300.0, 2.0};
  const double mass_kg = 0.1, x0_m = 0.002;
  const double omega = std::sqrt(gains.stiffness_N_per_m / mass_kg);
  const double zeta = gains.damping_N_s_per_m / (2.0 * mass_kg * omega);
  const double omega_d = omega * std::sqrt(1.0 - zeta * zeta);
  auto analytic_m = [&](double t_s) {
    return x0_m * std::exp(-zeta * omega * t_s) *
           (std::cos(omega_d * t_s) + zeta * omega / omega_d * std::sin(omega_d * t_s));
  };
  // Classical RK4 on (x, v), the proxy's acceleration -f / m.
  auto acceleration = [&](double x_m, double v_m_per_s) {
    return -ei::rigid_force_N(gains, Eigen::Vector3d(x_m, 0, 0), Eigen::Vector3d::Zero(),
                              Eigen::Vector3d(v_m_per_s, 0, 0), Eigen::Vector3d::Zero())
                .x() /
           mass_kg;
  };
  double x = x0_m, v = 0.0, max_error_m = 0.0;
  const double h = 1e-4;
  for (int k = 1; k <= 10000; ++k) {  // 1 s: about 8.7 periods
    const double v1 = v, a1 = acceleration(x, v);
    const double v2 = v + 0.5 * h * a1, a2 = acceleration(x + 0.5 * h * v1, v2);
    const double v3 = v + 0.5 * h * a2, a3 = acceleration(x + 0.5 * h * v2, v3);
    const double v4 = v + h * a3, a4 = acceleration(x + h * v3, v4);
    x += h / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4);
    v += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    max_error_m = std::max(max_error_m, std::abs(x - analytic_m(k * h)));
  }
  EXPECT_LT(max_error_m, 1e-9);
  // After 1 s the envelope is exp(-zeta w) = exp(-10) of the start (zeta = 0.183, w = 54.8 rad/s).
  EXPECT_LT(std::abs(x), 1.1 * x0_m * std::exp(-zeta * omega));
}
