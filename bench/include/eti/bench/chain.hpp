#pragma once
// Problem 1, the hanging chain / tube, exposed for the tests and the stability cases.
#include "eti/bench/problem.hpp"

namespace eti::bench {
struct ChainSpec {
  int links = 20;
  double link_length_m = 0.025;  // a 0.5 m tube
  double particle_mass_kg = 0.005;
  double tip_mass_ratio = 1.0;       // tip mass = ratio * particle mass (1:100 and 1:1000 in the issue)
  double compliance_m_per_N = 2e-4;  // per link: L / (E A) of a PVC tube wall, E ~ 10 MPa, A ~ 13 mm^2
  double gravity_m_per_s2 = 9.81;
};

struct ChainStatic {
  double max_tension_error = 0.0;          // max over links |mean lambda/h^2 - T| / T, mean over the second half (XPBD)
  double max_instant_tension_error = 0.0;  // the same with lambda of the last substep
  double max_stretch_error = 0.0;          // max over links |C - alpha T| / L
  double max_abs_c_over_l = 0.0;           // max |C| / L
  double top_tension_N = 0.0;              // time-averaged
  double analytic_top_tension_N = 0.0;
  double ms_per_frame = 0.0;
};

/// Starts the chain at its analytic equilibrium and runs `frames` frames; errors are measured after the last.
ChainStatic chain_static(const ChainSpec& spec, const SolverPoint& point, int frames);
Problem chain_problem(const ChainSpec& spec);
}  // namespace eti::bench
