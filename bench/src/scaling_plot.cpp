#include "eti/bench/scaling_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"

namespace eti::bench {
namespace {
constexpr double kWidth = 720, kHeight = 480, kLeft = 80, kRight = 200, kTop = 40, kBottom = 60;
constexpr std::array<const char*, 6> kColours{"#1f5fbf", "#d0421b", "#2a9d3a", "#8e44ad", "#b8860b", "#444444"};

struct Axes {
  double x0, x1, y0, y1;  // decades shown
  double px(double v) const { return kLeft + (std::log10(v) - x0) / (x1 - x0) * (kWidth - kLeft - kRight); }
  double py(double v) const {
    return kHeight - kBottom - (std::log10(v) - y0) / (y1 - y0) * (kHeight - kTop - kBottom);
  }
};

Axes axes_for(const std::vector<ScalingSeries>& series) {
  double x_lo = 1e300, x_hi = 0, y_lo = 1e300, y_hi = 0;
  for (const ScalingSeries& s : series) {
    if (s.points.empty()) throw eti::Error("scaling plot: series '" + s.name + "' has no points");
    for (const ScalingPoint& p : s.points) {
      if (!(p.particles > 0 && p.ms_per_step > 0)) throw eti::Error("scaling plot: a value is not positive");
      x_lo = std::min(x_lo, p.particles), x_hi = std::max(x_hi, p.particles);
      y_lo = std::min(y_lo, p.ms_per_step), y_hi = std::max(y_hi, p.ms_per_step);
    }
  }
  return {std::floor(std::log10(x_lo)), std::ceil(std::log10(x_hi)), std::floor(std::log10(y_lo)),
          std::ceil(std::log10(y_hi))};
}

std::string grid_and_labels(const Axes& a) {
  std::string svg;
  const auto line = [&](double x1, double y1, double x2, double y2, const char* style) {
    svg += fmt::format("<line x1='{:.1f}' y1='{:.1f}' x2='{:.1f}' y2='{:.1f}' {}/>\n", x1, y1, x2, y2, style);
  };
  for (double d = a.x0; d <= a.x1; ++d) {
    const double x = a.px(std::pow(10.0, d));
    line(x, kTop, x, kHeight - kBottom, "stroke='#ddd'");
    svg += fmt::format("<text x='{:.1f}' y='{:.1f}' text-anchor='middle'>{:g}</text>\n", x, kHeight - kBottom + 18,
                       std::pow(10.0, d));
  }
  for (double d = a.y0; d <= a.y1; ++d) {
    const double y = a.py(std::pow(10.0, d));
    line(kLeft, y, kWidth - kRight, y, "stroke='#ddd'");
    svg +=
        fmt::format("<text x='{:.1f}' y='{:.1f}' text-anchor='end'>{:g}</text>\n", kLeft - 6, y + 4, std::pow(10.0, d));
  }
  line(kLeft, kHeight - kBottom, kWidth - kRight, kHeight - kBottom, "stroke='black'");
  line(kLeft, kTop, kLeft, kHeight - kBottom, "stroke='black'");
  svg += fmt::format("<text x='{:.1f}' y='{:.1f}' text-anchor='middle'>particles (log)</text>\n",
                     (kLeft + kWidth - kRight) / 2, kHeight - 18);
  svg += fmt::format(
      "<text x='20' y='{:.1f}' transform='rotate(-90 20 {:.1f})' text-anchor='middle'>ms per step "
      "(log)</text>\n",
      (kTop + kHeight - kBottom) / 2, (kTop + kHeight - kBottom) / 2);
  return svg;
}

std::string series_path(const Axes& a, const ScalingSeries& s, const char* colour, int index) {
  std::string points;
  for (const ScalingPoint& p : s.points)
    points += fmt::format("{:.1f},{:.1f} ", a.px(p.particles), a.py(p.ms_per_step));
  const ScalingPoint& first = s.points.front();
  const ScalingPoint& last = s.points.back();
  const double linear_ms = first.ms_per_step * last.particles / first.particles;
  const double legend_y = kTop + 18.0 * index;
  return fmt::format(
      "<polyline points='{}' fill='none' stroke='{}' stroke-width='2'/>\n"
      "<line x1='{:.1f}' y1='{:.1f}' x2='{:.1f}' y2='{:.1f}' stroke='{}' stroke-dasharray='4 4'/>\n"
      "<line x1='{:.1f}' y1='{:.1f}' x2='{:.1f}' y2='{:.1f}' stroke='{}' stroke-width='2'/>\n"
      "<text x='{:.1f}' y='{:.1f}'>{}</text>\n",
      points, colour, a.px(first.particles), a.py(first.ms_per_step), a.px(last.particles), a.py(linear_ms), colour,
      kWidth - kRight + 12, legend_y, kWidth - kRight + 32, legend_y, colour, kWidth - kRight + 36, legend_y + 4,
      s.name);
}
}  // namespace

void write_scaling_svg(const std::vector<ScalingSeries>& series, const std::string& title,
                       const std::filesystem::path& path) {
  const Axes axes = axes_for(series);
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' font-family='sans-serif' font-size='12'>\n"
      "<rect width='100%' height='100%' fill='white'/>\n<text x='{}' y='24' font-size='15'>{}</text>\n",
      kWidth, kHeight, kLeft, title);
  svg += grid_and_labels(axes);
  for (std::size_t k = 0; k < series.size(); ++k)
    svg += series_path(axes, series[k], kColours[k % kColours.size()], static_cast<int>(k));
  svg += fmt::format("<text x='{:.1f}' y='{:.1f}' fill='#666'>dashed: time proportional to particles</text>\n",
                     kLeft + 8, kHeight - kBottom - 8);
  svg += "</svg>\n";
  eti::write_text_atomically(path, svg);
}
}  // namespace eti::bench
