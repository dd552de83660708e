#pragma once
// Why the engine is double: a minimal XPBD chain solver templated on the scalar type (float or double), the same
// algorithm as the engine's distance constraints (semi-implicit prediction, one Gauss-Seidel sweep of XPBD
// distance projections, velocity update), run at many substeps where h^2 becomes tiny.
#include <string>

namespace eti::bench {
struct PrecisionResult {
  double tension_error = 0.0;  // |lambda/h^2 - weight| / weight of the top link, hanging at rest
  double fall_m = 0.0;         // how far the tip of a single free particle fell in 0.5 s (analytic g t^2 / 2)
  double fall_error = 0.0;     // |fall - exact discrete fall| / exact
};

/// A `links`-link chain (5 g particles, 2.5 cm links, compliance alpha) hanging from a pin for `frames` frames of
/// 1/60 s at `substeps` substeps of 1 iteration, in scalar type `Real` (float or double); and a free particle
/// dropped from y = 0.5 m for 0.5 s in the same arithmetic.
template <typename Real>
PrecisionResult chain_solver(int links, int substeps, double compliance, int frames);

extern template PrecisionResult chain_solver<float>(int, int, double, int);
extern template PrecisionResult chain_solver<double>(int, int, double, int);
}  // namespace eti::bench
