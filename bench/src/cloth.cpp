// Problem 3: a 12 x 12 cloth pinned at two corners with compliant stretch; RMS vertex error at 1 s against a
// converged XPBD run (512 substeps), and the sag after settling as a function of the iteration count (XPBD's
// stiffness must not change with iterations; classic PBD's does).
#include "eti/bench/cloth.hpp"

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <memory>

#include "eti/bench/run.hpp"
#include "eti/sim/builder.hpp"

namespace eti::bench {
using namespace eti::sim;

namespace {
constexpr int nodes = 12;
constexpr double spacing_m = 0.02;
constexpr double particle_mass_kg = 0.01;
constexpr double bending_compliance = 10.0;  // a soft cloth: bending barely resists
}  // namespace

std::vector<Eigen::Vector3d> run_cloth(const SolverPoint& point, double compliance, int frames, double damping_per_s,
                                       double* ms_per_frame) {
  ModelBuilder builder;
  apply_point(builder, point);
  builder.settings().damping_per_s = damping_per_s;
  ClothSpec spec;
  spec.nx = nodes;
  spec.ny = nodes;
  spec.spacing_m = spacing_m;
  spec.particle_mass_kg = particle_mass_kg;
  if (point.method == Method::xpbd) {
    spec.stretch = Stiffness::xpbd(compliance);
    spec.bending = Stiffness::xpbd(bending_compliance);
  } else {
    spec.stretch = Stiffness::pbd(pbd_equivalent_stiffness(compliance, 2.0 / particle_mass_kg, frame_dt_s));
    spec.bending = Stiffness::pbd(
        pbd_equivalent_stiffness(bending_compliance, 4.0 / (particle_mass_kg * spacing_m * spacing_m), frame_dt_s));
  }
  const ClothIndices cloth = add_cloth(builder, spec);
  builder.pin(cloth.first_particle);
  builder.pin(cloth.first_particle + nodes - 1);
  const Model model = builder.build();
  State state = initial_state(model);
  const double ms = run_frames(model, state, frames, point, "cloth");
  if (ms_per_frame) *ms_per_frame = ms;
  return state.positions_m;
}

double cloth_rms_difference(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(a.size()));
}

double cloth_size_m() { return (nodes - 1) * spacing_m; }

double cloth_sag_m(const SolverPoint& point, double compliance) {
  const auto x = run_cloth(point, compliance, 180, 8.0, nullptr);  // 3 s, damped to rest
  double mean = 0.0;
  for (const auto& p : x) mean += p.y();
  return -mean / static_cast<double>(x.size());
}

Problem cloth_problem(double compliance) {
  Problem problem;
  problem.id = compliance > 0.0 ? fmt::format("cloth_alpha{:g}", compliance) : "cloth_alpha0";
  problem.title = fmt::format("cloth 12x12 pinned at two corners, stretch compliance {:g} m/N", compliance);
  problem.error_name = "RMS vertex error at 1 s vs converged / cloth size";
  auto reference = std::make_shared<std::vector<Eigen::Vector3d>>();
  problem.run = [compliance, reference](const SolverPoint& point) {
    if (reference->empty()) {
      SolverPoint fine;
      fine.substeps = 512;
      fine.threads = point.threads;
      *reference = run_cloth(fine, compliance, 60, 0.0, nullptr);
    }
    PointResult result;
    const auto x = run_cloth(point, compliance, 60, 0.0, &result.ms_per_frame);
    result.error = cloth_rms_difference(x, *reference) / cloth_size_m();
    return result;
  };
  return problem;
}
}  // namespace eti::bench
