#pragma once
// Small helpers shared by the problems: run frames with timing, and fail with a clear error when the engine does.
#include <string>

#include "eti/sim/builder.hpp"
#include "eti/sim/step.hpp"

namespace eti::bench {
struct SolverPoint;

/// Applies n, k, frame dt 1/60 s to a builder's settings.
void apply_point(eti::sim::ModelBuilder& builder, const SolverPoint& point);

/// Steps `frames` frames; returns the wall ms per frame. Throws eti::Error naming `what` when the solver fails.
double run_frames(const eti::sim::Model& model, eti::sim::State& state, int frames, const SolverPoint& point,
                  const std::string& what);

eti::sim::ExecutionOptions execution(const SolverPoint& point);
}  // namespace eti::bench
