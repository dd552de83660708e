// The plot of `eti bench realism`: per scene a panel, per seed row the seed's mean ± SD band and the expert's mean
// ± SD error bar on the row's seed scale, with the intermediate and novice means as marks. SVG, as scaling_plot.cpp.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "eti/bench/realism.hpp"
#include "eti/common/atomic_file.hpp"

namespace eti::bench {
namespace {
constexpr double kWidth = 1180, kLabel = 230, kPlotLeft = 250, kPlotRight = 720, kRowHeight = 24;
constexpr double kPanelHead = 56, kPanelGap = 30, kTop = 70;
constexpr double kRange = 5.0;  // the x axis shows -5..5 seed SDs; values beyond are drawn at the edge with an arrow
constexpr const char* kExpert = "#1f5fbf";
constexpr const char* kIntermediate = "#d08c1b";
constexpr const char* kNovice = "#c0392b";

double px(double z) {
  const double clipped = std::clamp(z, -kRange, kRange);
  return kPlotLeft + (clipped + kRange) / (2 * kRange) * (kPlotRight - kPlotLeft);
}

// The row's seed scale: seed SD, or one unit where the seed SD is 0.
double scale_of(const RealismRow& row) { return row.seed_value.sd > 0 ? row.seed_value.sd : 1.0; }
double z_of(const RealismRow& row, double value) { return (value - row.seed_value.mean) / scale_of(row); }

std::string number(double value) { return value == 0.0 ? "0" : fmt::format("{:.3g}", value); }

std::string axis(double top, double bottom) {
  std::string svg = fmt::format("<rect x='{:.1f}' y='{:.1f}' width='{:.1f}' height='{:.1f}' fill='#e8e8e8'/>\n", px(-1),
                                top, px(1) - px(-1), bottom - top);
  for (int z = -static_cast<int>(kRange); z <= static_cast<int>(kRange); ++z) {
    svg += fmt::format("<line x1='{0:.1f}' y1='{1:.1f}' x2='{0:.1f}' y2='{2:.1f}' stroke='{3}'/>\n", px(z), top, bottom,
                       z == 0 ? "#555" : "#ccc");
    svg += fmt::format("<text x='{:.1f}' y='{:.1f}' text-anchor='middle' fill='#555'>{:+d}</text>\n", px(z),
                       bottom + 14, z);
  }
  svg += fmt::format(
      "<text x='{:.1f}' y='{:.1f}' text-anchor='middle' fill='#555'>(value - seed mean) / seed SD (grey: the seed's "
      "mean ± SD; arrows: beyond ±{:g})</text>\n",
      (kPlotLeft + kPlotRight) / 2, bottom + 30, kRange);
  return svg;
}

std::string arrow_if_clipped(double z, double y, const char* colour) {
  if (std::abs(z) <= kRange) return "";
  const double x = px(z), d = z > 0 ? 1.0 : -1.0;  // a triangle just past the axis' edge, pointing outward
  return fmt::format("<polygon points='{:.1f},{:.1f} {:.1f},{:.1f} {:.1f},{:.1f}' fill='{}'/>\n", x + 15 * d, y,
                     x + 7 * d, y - 5, x + 7 * d, y + 5, colour);
}

std::string preset_mark(const RealismRow& row, const std::string& preset, double y, const char* colour) {
  const auto found = row.presets.find(preset);
  if (found == row.presets.end() || !found->second.mean) return "";
  const double z = z_of(row, *found->second.mean);
  return fmt::format("<circle cx='{:.1f}' cy='{:.1f}' r='4' fill='none' stroke='{}' stroke-width='1.5'/>\n", px(z), y,
                     colour) +
         arrow_if_clipped(z, y, colour);
}

std::string expert_bar(const RealismRow& row, double y) {
  if (!row.expert.mean) return "";
  const double z = z_of(row, *row.expert.mean);
  std::string svg;
  if (row.expert.sd) {
    const double lo = z_of(row, *row.expert.mean - *row.expert.sd), hi = z_of(row, *row.expert.mean + *row.expert.sd);
    svg += fmt::format(
        "<line x1='{0:.1f}' y1='{2:.1f}' x2='{1:.1f}' y2='{2:.1f}' stroke='{3}' stroke-width='2'/>\n"
        "<line x1='{0:.1f}' y1='{4:.1f}' x2='{0:.1f}' y2='{5:.1f}' stroke='{3}' stroke-width='2'/>\n"
        "<line x1='{1:.1f}' y1='{4:.1f}' x2='{1:.1f}' y2='{5:.1f}' stroke='{3}' stroke-width='2'/>\n",
        px(lo), px(hi), y, kExpert, y - 4, y + 4);
  }
  svg += fmt::format("<circle cx='{:.1f}' cy='{:.1f}' r='4.5' fill='{}'/>\n", px(z), y, kExpert);
  return svg + arrow_if_clipped(z, y, kExpert);
}

std::string row_text(const RealismRow& row, double y) {
  const std::string unit = row.seed.unit == "1" ? "" : " " + row.seed.unit;
  std::string expert = "NA";
  if (row.expert.mean)
    expert = row.expert.sd ? fmt::format("{} ± {}", number(*row.expert.mean), number(*row.expert.sd))
                           : number(*row.expert.mean);
  std::string z = row.z ? fmt::format("z {:+.2f}", *row.z) : "";
  if (row.z && std::isinf(*row.z)) z = *row.z > 0 ? "z +inf" : "z -inf";
  return fmt::format(
      "<text x='{:.1f}' y='{:.1f}' text-anchor='end'>{}{}</text>\n"
      "<text x='{:.1f}' y='{:.1f}'>seed {:g} ± {:g}, expert {}{} <tspan fill='{}'>{}</tspan></text>\n",
      kLabel, y + 4, row.seed.feature, row.seed.unit == "1" ? "" : " (" + row.seed.unit + ")", kPlotRight + 34, y + 4,
      row.seed_value.mean, row.seed_value.sd, expert, unit, row.z_pass ? "#2a7d2a" : "#b03020", z);
}

std::string panel(const RealismReport& report, double top) {
  const double rows_top = top + kPanelHead, bottom = rows_top + kRowHeight * static_cast<double>(report.rows.size());
  int expert_n = 0;
  for (const RealismRow& row : report.rows) expert_n = std::max(expert_n, row.expert.n);
  std::string svg = fmt::format(
      "<text x='20' y='{:.1f}' font-size='14' font-weight='bold'>{} against the seed's condition ({}), table 5.5: "
      "expert {} of {} rows within 1 SD (n = {})</text>\n",
      top + 24, report.scene, report.condition, report.z_passes(), report.rows.size(), expert_n);
  svg += axis(rows_top, bottom);
  for (std::size_t k = 0; k < report.rows.size(); ++k) {
    const RealismRow& row = report.rows[k];
    const double y = rows_top + kRowHeight * (static_cast<double>(k) + 0.5);
    svg += row_text(row, y);
    svg += preset_mark(row, "novice", y, kNovice) + preset_mark(row, "intermediate", y, kIntermediate);
    svg += expert_bar(row, y);
  }
  return svg;
}

double panel_height(const RealismReport& report) {
  return kPanelHead + kRowHeight * static_cast<double>(report.rows.size()) + 40 + kPanelGap;
}
}  // namespace

void write_realism_svg(const std::vector<RealismReport>& reports, const std::filesystem::path& path) {
  double height = kTop + 10;
  for (const RealismReport& report : reports) height += panel_height(report);
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{:.0f}' font-family='sans-serif' font-size='12'>\n"
      "<rect width='100%' height='100%' fill='white'/>\n"
      "<text x='20' y='28' font-size='16'>eti bench realism: synthetic trials against the seed's subjects "
      "(table 5.5)</text>\n",
      kWidth, height);
  svg += fmt::format(
      "<circle cx='30' cy='50' r='4.5' fill='{0}'/><line x1='20' y1='50' x2='40' y2='50' stroke='{0}' "
      "stroke-width='2'/><text x='48' y='54'>expert mean ± SD</text>\n"
      "<circle cx='200' cy='50' r='4' fill='none' stroke='{1}' stroke-width='1.5'/><text x='210' y='54'>"
      "intermediate mean</text>\n"
      "<circle cx='350' cy='50' r='4' fill='none' stroke='{2}' stroke-width='1.5'/><text x='360' y='54'>novice "
      "mean</text>\n<rect x='470' y='44' width='20' height='12' fill='#e8e8e8'/><text x='496' y='54'>seed mean ± SD "
      "(rows with seed SD 0: ± 1 unit)</text>\n",
      kExpert, kIntermediate, kNovice);
  double top = kTop;
  for (const RealismReport& report : reports) {
    svg += panel(report, top);
    top += panel_height(report);
  }
  svg += "</svg>\n";
  eti::write_text_atomically(path, svg);
}
}  // namespace eti::bench
