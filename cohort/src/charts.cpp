#include "eti/cohort/charts.hpp"

#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "eti/common/error.hpp"

namespace eti::cohort {
namespace {
struct SurfaceCloser {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextCloser {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

struct Canvas {
  std::unique_ptr<cairo_surface_t, SurfaceCloser> surface;
  std::unique_ptr<cairo_t, ContextCloser> context;
  Canvas(int width, int height)
      : surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height)), context(cairo_create(surface.get())) {
    cairo_t* cr = context.get();
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  }
  cairo_t* cr() const { return context.get(); }
  std::string png() const {
    cairo_surface_flush(surface.get());
    std::string bytes;
    auto append = [](void* closure, const unsigned char* data, unsigned int length) -> cairo_status_t {
      static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
      return CAIRO_STATUS_SUCCESS;
    };
    if (cairo_surface_write_to_png_stream(surface.get(), append, &bytes) != CAIRO_STATUS_SUCCESS)
      throw Error("chart: cairo could not encode the PNG");
    return bytes;
  }
};

void text_at(cairo_t* cr, double x, double y, const std::string& text, double align = 0.0) {
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, x - align * ext.width - ext.x_bearing, y);
  cairo_show_text(cr, text.c_str());
}

void title(cairo_t* cr, int width, const std::string& text) {
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_set_font_size(cr, 14);
  text_at(cr, width / 2.0, 20, text, 0.5);
  cairo_set_font_size(cr, 11);
}

std::string number_label(double v) { return fmt::format("{:.3g}", v); }
std::string tick_label(double v) { return fmt::format("{:g}", v); }

bool all_whole(const std::vector<double>& values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return v == std::round(v); });
}

// A nice step as (tenths, exponent): step = tenths x 10^(exponent - 1) with tenths in {10, 20, 25, 50}, so that each
// tick k x step is computed as the integer k x tenths scaled by an exact power of ten (0.7, not 0.7000000000000001).
struct Step {
  long long tenths = 10;
  int exponent = 0;
  double value() const { return static_cast<double>(tenths) * std::pow(10.0, exponent - 1); }
  double tick(long long k) const {
    const long long n = k * tenths;
    return exponent >= 1 ? static_cast<double>(n) * std::pow(10.0, exponent - 1)
                         : static_cast<double>(n) / std::pow(10.0, 1 - exponent);
  }
};

std::vector<double> ticks_with(const Step& step, double lo, double hi) {
  std::vector<double> ticks;
  for (auto k = static_cast<long long>(std::ceil(lo / step.value() - 1e-9)); step.tick(k) <= hi; ++k)
    ticks.push_back(step.tick(k) + 0.0);  // + 0.0: no "-0"
  return ticks;
}

// The y axis and the x axis of a plot area, in the charts' grey.
void draw_axes(cairo_t* cr, double left, double right, double top, double bottom) {
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  cairo_set_line_width(cr, 1);
  cairo_move_to(cr, left, top);
  cairo_line_to(cr, left, bottom);
  cairo_line_to(cr, right, bottom);
  cairo_stroke(cr);
}
}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int max_ticks, bool whole_numbers) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi) || max_ticks < 2) return {lo};
  // The smallest step whose ticks inside [lo, hi] are at most max_ticks.
  const int first_exponent = static_cast<int>(std::floor(std::log10((hi - lo) / max_ticks)));
  for (int exponent = whole_numbers ? std::max(0, first_exponent) : first_exponent;; ++exponent)
    for (const long long tenths : {10LL, 20LL, 25LL, 50LL}) {
      if (whole_numbers && tenths == 25) continue;
      const std::vector<double> ticks = ticks_with(Step{tenths, exponent}, lo, hi);
      if (static_cast<int>(ticks.size()) <= max_ticks) return ticks.empty() ? std::vector<double>{lo} : ticks;
    }
}

std::string bar_chart_png(const std::string& heading, const std::vector<std::string>& labels,
                          const std::vector<double>& values, const std::string& y_label, int width, int height) {
  if (labels.size() != values.size() || values.empty()) throw Error("chart: labels and values differ or are empty");
  Canvas canvas(width, height);
  cairo_t* cr = canvas.cr();
  title(cr, width, heading);
  const double left = 56, right = width - 16.0, top = 34, bottom = height - 40.0;
  const std::vector<double> ticks =
      nice_ticks(0, std::max(1.0, *std::max_element(values.begin(), values.end())), 5, all_whole(values));
  const double top_value = std::max(ticks.back(), *std::max_element(values.begin(), values.end())) * 1.1;
  draw_axes(cr, left, right, top, bottom);
  for (const double v : ticks) text_at(cr, left - 6, bottom - (bottom - top) * v / top_value + 4, tick_label(v), 1.0);
  const double slot = (right - left) / static_cast<double>(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double h = (bottom - top) * values[i] / top_value;
    const double x = left + slot * static_cast<double>(i) + slot * 0.15;
    cairo_set_source_rgb(cr, 0.25, 0.45, 0.75);
    cairo_rectangle(cr, x, bottom - h, slot * 0.7, h);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    text_at(cr, x + slot * 0.35, bottom + 16, labels[i], 0.5);
    text_at(cr, x + slot * 0.35, bottom - h - 4, number_label(values[i]), 0.5);
  }
  text_at(cr, (left + right) / 2, height - 6.0, y_label, 0.5);
  return canvas.png();
}

std::string line_chart_png(const std::string& heading, const std::vector<Series>& series, double y_min, double y_max,
                           const std::string& x_label, const std::string& y_label, int width, int height) {
  if (!(y_max > y_min)) throw Error("chart: empty y range");
  double x_lo = 1e300, x_hi = -1e300;
  for (const Series& s : series) {
    if (s.x.size() != s.y.size()) throw Error("chart: a series has unequal x and y");
    for (double x : s.x) x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x);
  }
  if (!(x_hi >= x_lo)) x_lo = 0, x_hi = 1;
  if (x_hi == x_lo) x_lo -= 1, x_hi += 1;
  Canvas canvas(width, height);
  cairo_t* cr = canvas.cr();
  title(cr, width, heading);
  const double left = 50, right = width - 110.0, top = 34, bottom = height - 38.0;
  auto px = [&](double x) { return left + (right - left) * (x - x_lo) / (x_hi - x_lo); };
  auto py = [&](double y) { return bottom - (bottom - top) * (std::clamp(y, y_min, y_max) - y_min) / (y_max - y_min); };
  draw_axes(cr, left, right, top, bottom);
  bool whole_x = true;
  for (const Series& s : series) whole_x = whole_x && all_whole(s.x);
  const bool whole_y = all_whole({y_min, y_max}) && y_max - y_min <= 10;
  for (const double v : nice_ticks(y_min, y_max, 6, whole_y)) text_at(cr, left - 6, py(v) + 4, tick_label(v), 1.0);
  for (const double v : nice_ticks(x_lo, x_hi, 8, whole_x)) text_at(cr, px(v), bottom + 14, tick_label(v), 0.5);
  const double colours[3][3] = {{0.8, 0.3, 0.1}, {0.2, 0.4, 0.8}, {0.2, 0.6, 0.3}};
  for (std::size_t s = 0; s < series.size(); ++s) {
    const double* c = colours[s % 3];
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_set_line_width(cr, 2);
    const double dash[] = {5.0, 4.0};
    cairo_set_dash(cr, dash, series[s].dashed ? 2 : 0, 0);
    for (std::size_t i = 0; i < series[s].x.size(); ++i) {
      if (i == 0)
        cairo_move_to(cr, px(series[s].x[i]), py(series[s].y[i]));
      else
        cairo_line_to(cr, px(series[s].x[i]), py(series[s].y[i]));
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, dash, 0, 0);
    for (std::size_t i = 0; i < series[s].x.size(); ++i) {
      cairo_arc(cr, px(series[s].x[i]), py(series[s].y[i]), 3.5, 0, 2 * M_PI);
      cairo_fill(cr);
    }
    cairo_rectangle(cr, right + 10, top + 8 + 18.0 * static_cast<double>(s), 12, 3);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    text_at(cr, right + 26, top + 14 + 18.0 * static_cast<double>(s), series[s].name);
  }
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text_at(cr, (left + right) / 2, height - 6.0, x_label, 0.5);
  text_at(cr, 4, top - 4, y_label);
  return canvas.png();
}

std::string diverging_bars_png(const std::string& heading, const std::vector<std::string>& labels,
                               const std::vector<double>& values, double limit, int width) {
  if (labels.size() != values.size() || values.empty()) throw Error("chart: labels and values differ or are empty");
  const int row_h = 16;
  const int height = 50 + row_h * static_cast<int>(values.size()) + 20;
  Canvas canvas(width, height);
  cairo_t* cr = canvas.cr();
  title(cr, width, heading);
  const double left = 190, right = width - 20.0, top = 36;
  const double mid = (left + right) / 2, half = (right - left) / 2;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double y = top + row_h * static_cast<double>(i);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    text_at(cr, left - 6, y + 11, labels[i], 1.0);
    if (!std::isfinite(values[i])) continue;
    const double v = std::clamp(values[i], -limit, limit) / limit * half;
    if (values[i] > 0)
      cairo_set_source_rgb(cr, 0.8, 0.35, 0.2);
    else
      cairo_set_source_rgb(cr, 0.25, 0.5, 0.75);
    cairo_rectangle(cr, std::min(mid, mid + v), y + 2, std::fabs(v), row_h - 4);
    cairo_fill(cr);
  }
  const double bottom = top + row_h * static_cast<double>(values.size());
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  cairo_set_line_width(cr, 1);
  cairo_move_to(cr, mid, top - 2);
  cairo_line_to(cr, mid, bottom);
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text_at(cr, left, bottom + 14, fmt::format("-{:g}", limit), 0.0);
  text_at(cr, mid, bottom + 14, "0 (cohort mean)", 0.5);
  text_at(cr, right, bottom + 14, fmt::format("+{:g} SD", limit), 1.0);
  return canvas.png();
}

std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}
}  // namespace eti::cohort
