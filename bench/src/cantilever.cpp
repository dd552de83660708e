// Problem 2: a cantilever ribbon (2 particles wide, rigid stretch, dihedral bending of compliance alpha_b) clamped
// at one end under a weak gravity so the deflection stays small. Released flat, it oscillates about its static
// deflection: the mean tip deflection is compared with q L^4 / (8 EI), the oscillation with the first mode frequency
// (1.875^2 / 2 pi) sqrt(EI / (rho A L^4)), and the decay of the peaks gives the numerical damping ratio.
// EI: the effective bending stiffness of the discrete ribbon, calibrated once from a converged run (documented in
// bench/accuracy/README.md together with the nominal s / alpha_b of the rung hinges).
#include "eti/bench/cantilever.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <optional>

#include "eti/bench/run.hpp"
#include "eti/sim/builder.hpp"

namespace eti::bench {
using namespace eti::sim;

namespace {
constexpr int columns = 22;  // columns 0 and 1 clamped; free length 20 spacings
constexpr double spacing_m = 0.01;
constexpr double particle_mass_kg = 1e-3;
constexpr double bending_compliance = 4.0;  // rad / (N m): first mode near 1.5 Hz, well sampled at 60 Hz
constexpr double gravity_m_per_s2 = 0.25;   // small deflection (about 2 % of the length)
constexpr double duration_s = 4.0;
}  // namespace

double cantilever_length_m() { return (columns - 2) * spacing_m; }
double cantilever_mass_per_length() { return 2.0 * particle_mass_kg / spacing_m; }
double cantilever_load_N_per_m() { return cantilever_mass_per_length() * gravity_m_per_s2; }
double cantilever_nominal_ei() { return spacing_m / bending_compliance; }

CantileverResult run_cantilever(const SolverPoint& point) {
  ModelBuilder builder;
  apply_point(builder, point);
  builder.settings().gravity_m_per_s2 = {0.0, -gravity_m_per_s2, 0.0};
  ClothSpec spec;
  spec.nx = columns;
  spec.ny = 2;
  spec.spacing_m = spacing_m;
  spec.particle_mass_kg = particle_mass_kg;
  spec.stretch = Stiffness::rigid();
  spec.bending = point.method == Method::xpbd
                     ? Stiffness::xpbd(bending_compliance)
                     // A hinge's angle has inverse mass of order 1 / (m s^2) summed over its 4 particles.
                     : Stiffness::pbd(pbd_equivalent_stiffness(
                           bending_compliance, 4.0 / (particle_mass_kg * spacing_m * spacing_m), frame_dt_s));
  if (point.method == Method::pbd) spec.stretch = Stiffness::pbd(1.0);
  const ClothIndices cloth = add_cloth(builder, spec);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) builder.pin(cloth.first_particle + j * columns + i);
  const Model model = builder.build();
  State state = initial_state(model);
  const std::size_t tip_a = static_cast<std::size_t>(cloth.first_particle + columns - 1);
  const std::size_t tip_b = static_cast<std::size_t>(cloth.first_particle + 2 * columns - 1);
  std::vector<double> tip;
  double total_ms = 0.0;
  const int frames = static_cast<int>(std::lround(duration_s / frame_dt_s));
  for (int f = 0; f < frames; ++f) {
    total_ms += run_frames(model, state, 1, point, "cantilever");
    tip.push_back(0.5 * (state.positions_m[tip_a].y() + state.positions_m[tip_b].y()));
  }
  CantileverResult out;
  out.ms_per_frame = total_ms / frames;
  // Static deflection: the mean over whole periods; first find crossings of the running mean.
  double mean = 0.0;
  for (double y : tip) mean += y;
  mean /= static_cast<double>(tip.size());
  std::vector<double> ups;
  for (std::size_t i = 1; i < tip.size(); ++i)
    if (tip[i - 1] < mean && tip[i] >= mean)
      ups.push_back((static_cast<double>(i) - (tip[i] - mean) / (tip[i] - tip[i - 1])) * frame_dt_s);
  if (ups.size() >= 3) {
    // Mean over the whole periods between the first and the last up-crossing.
    const auto first = static_cast<std::size_t>(std::ceil(ups.front() / frame_dt_s));
    const auto last = static_cast<std::size_t>(std::floor(ups.back() / frame_dt_s));
    double sum = 0.0;
    for (std::size_t i = first; i <= last && i < tip.size(); ++i) sum += tip[i];
    mean = sum / static_cast<double>(last - first + 1);
    out.frequency_Hz = static_cast<double>(ups.size() - 1) / (ups.back() - ups.front());
  }
  out.deflection_m = -mean;
  // Damping ratio from the peaks of |y - mean| (log decrement between the first and the last troughs).
  std::vector<double> troughs;
  for (std::size_t i = 1; i + 1 < tip.size(); ++i)
    if (tip[i] < tip[i - 1] && tip[i] <= tip[i + 1] && tip[i] < mean) troughs.push_back(mean - tip[i]);
  if (troughs.size() >= 2 && troughs.back() > 0.0)
    out.damping_ratio =
        std::log(troughs.front() / troughs.back()) / (2.0 * std::numbers::pi * static_cast<double>(troughs.size() - 1));
  return out;
}

double cantilever_calibrated_ei() {
  static const double ei = [] {
    SolverPoint converged;
    converged.substeps = 128;
    converged.iterations = 8;
    const CantileverResult r = run_cantilever(converged);
    const double l = cantilever_length_m();
    return cantilever_load_N_per_m() * l * l * l * l / (8.0 * r.deflection_m);
  }();
  return ei;
}

double cantilever_analytic_frequency_Hz(double ei) {
  const double l = cantilever_length_m();
  return 1.875104 * 1.875104 / (2.0 * std::numbers::pi) *
         std::sqrt(ei / (cantilever_mass_per_length() * l * l * l * l));
}

Problem cantilever_problem() {
  Problem problem;
  problem.id = "cantilever";
  problem.title = "cantilever ribbon, small deflection qL^4/(8EI)";
  problem.error_name = "relative tip deflection error";
  problem.run = [](const SolverPoint& point) {
    const double ei = cantilever_calibrated_ei();
    const double l = cantilever_length_m();
    const double analytic = cantilever_load_N_per_m() * l * l * l * l / (8.0 * ei);
    const CantileverResult r = run_cantilever(point);
    PointResult result;
    result.error = std::abs(r.deflection_m - analytic) / analytic;
    result.ms_per_frame = r.ms_per_frame;
    result.figures["deflection_m"] = r.deflection_m;
    result.figures["analytic_deflection_m"] = analytic;
    const double f = cantilever_analytic_frequency_Hz(ei);
    result.figures["frequency_Hz"] = r.frequency_Hz;
    result.figures["analytic_frequency_Hz"] = f;
    result.figures["frequency_error"] = r.frequency_Hz > 0.0 ? std::abs(r.frequency_Hz - f) / f : 1.0;
    result.figures["damping_ratio"] = r.damping_ratio;
    return result;
  };
  return problem;
}
}  // namespace eti::bench
