#pragma once
// PNG charts drawn with cairo, and the base64 text that embeds them in the HTML report as data URIs.
#include <string>
#include <vector>

namespace eti::cohort {

/// Vertical bars with a label under each (e.g. trials per predicted score).
std::string bar_chart_png(const std::string& title, const std::vector<std::string>& labels,
                          const std::vector<double>& values, const std::string& y_label, int width = 480,
                          int height = 300);

/// A learning curve: points (x, y) of one series joined by lines, y over [y_min, y_max], optional second series
/// (drawn dashed), e.g. predicted and expected score over trial number.
struct Series {
  std::string name;
  std::vector<double> x, y;
  bool dashed = false;
};
std::string line_chart_png(const std::string& title, const std::vector<Series>& series, double y_min, double y_max,
                           const std::string& x_label, const std::string& y_label, int width = 480, int height = 260);

/// Horizontal bars around zero (e.g. a trainee's feature z-scores against the cohort), clipped at +-limit.
std::string diverging_bars_png(const std::string& title, const std::vector<std::string>& labels,
                               const std::vector<double>& values, double limit, int width = 520);

/// Axis ticks people read at a glance: multiples of 1, 2, 2.5 or 5 times a power of ten inside [lo, hi], at most
/// `max_ticks` of them; `whole_numbers` (counts, trial numbers, scores) keeps to integer steps of 1, 2 or 5 x 10^k.
std::vector<double> nice_ticks(double lo, double hi, int max_ticks, bool whole_numbers);

/// RFC 4648 base64.
std::string base64(const std::string& bytes);
}  // namespace eti::cohort
