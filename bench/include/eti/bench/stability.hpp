#pragma once
// `eti bench stability`: stiff and extreme cases of issue 4, each with a pass/fail verdict and the figure that
// decided it. Pass = finite, bounded (no explosion), no tunnelling beyond the margin, or a clear error status from
// the engine; never a silent NaN or a hang (cases that could hang run in a child process with a time limit).
#include <string>
#include <vector>

namespace eti::bench {
struct StabilityCase {
  std::string name;
  bool passed = false;
  std::string figure;  // what decided it
  /// A demonstration row: a configuration expected to fail (float arithmetic, collision once per frame) that shows
  /// why the supported one is needed, or a known engine limitation reported upstream; not counted in the verdict.
  bool demonstration = false;
  std::string why_expected;  // for demonstration rows
};

struct StabilityOptions {
  int many_particles = 1000000;  // "1e6 particles on one grid cell"
  double hang_timeout_s = 60.0;
};

std::vector<StabilityCase> run_stability(const StabilityOptions& options);
std::string stability_markdown(const std::vector<StabilityCase>& cases, const std::string& command);
}  // namespace eti::bench
