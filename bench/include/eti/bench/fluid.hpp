#pragma once
// Problem 6, position-based fluids: hydrostatic column and dam break.
#include <vector>

#include "eti/bench/problem.hpp"
#include "eti/sim/model.hpp"

namespace eti::bench {
struct Hydrostatic {
  double mean_density_error = 0.0;      // mean rho/rho0 - 1 (engine residual)
  double max_compression = 0.0;         // max(rho/rho0 - 1, 0)
  double interior_density_error = 0.0;  // mean rho/rho0 - 1 over particles whose kernel lies inside the fluid
  double lower_density_ratio = 0.0;     // interior particles in the lowest quarter
  double upper_density_ratio = 0.0;     // interior particles in the upper half
  double column_height_m = 0.0;
  double ms_per_frame = 0.0;
};
Hydrostatic hydrostatic_column(const SolverPoint& point, int frames);
/// An nx x ny x nz PBF column at 2 cm spacing in a box of its footprint, lifted by `lift_m`.
eti::sim::Model hydrostatic_model(const SolverPoint& point, int nx, int ny, int nz, double lift_m);

struct DamBreakPoint {
  double t = 0.0;       // T = t sqrt(2 g / a)
  double z_data = 0.0;  // Martin & Moyce
  double z_sim = 0.0;
};
struct DamBreak {
  std::vector<DamBreakPoint> points;
  double rms_relative_error = 0.0;
  double ms_per_frame = 0.0;
};
DamBreak dam_break(const SolverPoint& point);

Problem hydrostatic_problem();
Problem dam_break_problem();
}  // namespace eti::bench
