#pragma once
// The accuracy problems of issue 4: each builds a particle Model with ModelBuilder, runs it at one solver setting
// (substeps n, iterations k, classic PBD or XPBD) and returns its error against an analytic or converged reference.
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace eti::bench {
enum class Method { xpbd, pbd };
const char* method_name(Method method);

/// One point of a sweep. Frame dt is fixed at 1/60 s for every problem.
struct SolverPoint {
  int substeps = 1;
  int iterations = 1;
  Method method = Method::xpbd;
  int threads = 1;
};

/// What one run of a problem measured: its primary error (the one plotted), the wall time of its timed run, and
/// extra named figures that go into the CSV.
struct PointResult {
  double error = 0.0;
  double ms_per_frame = 0.0;
  std::map<std::string, double> figures;
};

struct Problem {
  std::string id;               // file stem: chain_1to100, pendulum, ...
  std::string title;            // for plots and the summary
  std::string error_name;       // what `error` is, with its unit
  bool has_pbd_variant = true;  // false where the problem's constraints have no PBD/XPBD distinction
  std::function<PointResult(const SolverPoint&)> run;
};

/// All problems in the order of the list (chain, cantilever, cloth, soft block, pendulum, PBF).
std::vector<Problem> accuracy_problems();

/// XPBD compliance alpha expressed as the classic PBD stiffness that makes the first projection of one iteration
/// identical at substep h: k = 1 / (1 + alpha / (w h^2)), w the summed inverse mass. Used to give every PBD variant
/// the material its XPBD twin has at the calibration point n = k = 1 (PBD then drifts stiffer as n or k grow).
double pbd_equivalent_stiffness(double compliance, double inverse_mass_sum, double substep_s);

inline constexpr double frame_dt_s = 1.0 / 60.0;
}  // namespace eti::bench
