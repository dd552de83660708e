#include "eti/bench/run.hpp"

#include <fmt/format.h>

#include <chrono>

#include "eti/bench/problem.hpp"
#include "eti/common/error.hpp"

namespace eti::bench {
const char* method_name(Method method) { return method == Method::xpbd ? "xpbd" : "pbd"; }

double pbd_equivalent_stiffness(double compliance, double inverse_mass_sum, double substep_s) {
  return 1.0 / (1.0 + compliance / (inverse_mass_sum * substep_s * substep_s));
}

void apply_point(eti::sim::ModelBuilder& builder, const SolverPoint& point) {
  builder.settings().frame_dt_s = frame_dt_s;
  builder.settings().substeps = point.substeps;
  builder.settings().iterations = point.iterations;
}

eti::sim::ExecutionOptions execution(const SolverPoint& point) {
  eti::sim::ExecutionOptions options;
  options.threads = point.threads;
  return options;
}

double run_frames(const eti::sim::Model& model, eti::sim::State& state, int frames, const SolverPoint& point,
                  const std::string& what) {
  const auto options = execution(point);
  const auto started = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f)
    if (eti::sim::step(model, state, {}, options) != eti::sim::SolverStatus::ok)
      throw Error(fmt::format("{}: engine failed at frame {} (n={}, k={}, {}): {}", what, state.frame, point.substeps,
                              point.iterations, method_name(point.method), state.failure));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  return frames > 0 ? ms / frames : 0.0;
}
}  // namespace eti::bench
