#pragma once
// A log-log plot of time per step against particle count (`eti bench sim --size`), written as SVG.
#include <filesystem>
#include <string>
#include <vector>

namespace eti::bench {
struct ScalingPoint {
  double particles = 0.0;
  double ms_per_step = 0.0;
};

struct ScalingSeries {
  std::string name;  // e.g. "cloth, 1 thread"
  std::vector<ScalingPoint> points;
};

/// Writes the series on log-log axes, each with a dashed line of slope 1 (time proportional to particles) through
/// its first point. Atomic; throws eti::Error when a series is empty or a value is not positive.
void write_scaling_svg(const std::vector<ScalingSeries>& series, const std::string& title,
                       const std::filesystem::path& path);
}  // namespace eti::bench
