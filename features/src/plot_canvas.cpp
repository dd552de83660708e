#include "plot_canvas.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"

namespace eti::features::plot {

std::vector<double> nice_ticks(Range range, int target) {
  const double span = range.hi - range.lo;
  if (!(span > 0) || !std::isfinite(span)) return {range.lo};
  const double raw = span / std::max(target, 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double factor : {1.0, 2.0, 5.0, 10.0})
    if (factor * magnitude >= raw) {
      step = factor * magnitude;
      break;
    }
  std::vector<double> ticks;
  for (double v = std::ceil(range.lo / step) * step; v <= range.hi + 1e-9 * step; v += step)
    ticks.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
  return ticks;
}

Range padded_range(double lo, double hi) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (hi - lo < 1e-12) {
    const double half = std::max(1.0, std::fabs(lo) * 0.1);
    return {lo - half, hi + half};
  }
  const double pad = 0.05 * (hi - lo);
  return {lo - pad, hi + pad};
}

Canvas::Canvas(int width_px, int height_px)
    : surface_(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width_px, height_px)),
      cr_(cairo_create(surface_.get())),
      width_px_(width_px) {
  if (cairo_surface_status(surface_.get()) != CAIRO_STATUS_SUCCESS) throw Error("plot: cannot create cairo surface");
  cairo_set_source_rgb(cr(), 1, 1, 1);
  cairo_paint(cr());
  cairo_select_font_face(cr(), "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
}

void Canvas::title(const std::string& text) {
  cairo_save(cr());
  cairo_set_source_rgb(cr(), 0, 0, 0);
  cairo_select_font_face(cr(), "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr(), 16);
  cairo_text_extents_t extents;
  cairo_text_extents(cr(), text.c_str(), &extents);
  cairo_move_to(cr(), (width_px_ - extents.width) / 2, 24);
  cairo_show_text(cr(), text.c_str());
  cairo_restore(cr());
}

void Canvas::save_png(const std::filesystem::path& path) const {
  cairo_surface_flush(surface_.get());
  write_file_atomically(path, [&](const std::filesystem::path& temp) {
    if (cairo_surface_write_to_png(surface_.get(), temp.c_str()) != CAIRO_STATUS_SUCCESS)
      throw Error(fmt::format("plot: cannot write {}", path.string()));
  });
}

Panel::Panel(const Canvas& canvas, double x, double y, double w, double h, Range x_range, Range y_range)
    : cr_(canvas.cr()), x_(x), y_(y), w_(w), h_(h), xr_(x_range), yr_(y_range) {}

double Panel::px(double x) const { return x_ + (x - xr_.lo) / (xr_.hi - xr_.lo) * w_; }
double Panel::py(double y) const { return y_ + h_ - (y - yr_.lo) / (yr_.hi - yr_.lo) * h_; }

namespace {
void text_at(cairo_t* cr, const std::string& text, double x, double y, double align_x, double align_y) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  cairo_move_to(cr, x - align_x * e.width - e.x_bearing, y - align_y * e.height - e.y_bearing);
  cairo_show_text(cr, text.c_str());
}

std::string tick_label(double v, const std::vector<double>& ticks) {
  const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1.0;
  const int decimals = std::clamp(static_cast<int>(-std::floor(std::log10(step) + 1e-9)), 0, 6);
  return fmt::format("{:.{}f}", v, decimals);
}
}  // namespace

void Panel::axes(const std::string& x_label, const std::string& y_label, const std::string& heading) {
  cairo_save(cr_);
  cairo_set_font_size(cr_, 11);
  // Grid and ticks.
  cairo_set_line_width(cr_, 1.0);
  const auto x_ticks = nice_ticks(xr_, 10), y_ticks = nice_ticks(yr_, 6);
  for (double v : x_ticks) {
    cairo_set_source_rgb(cr_, 0.9, 0.9, 0.9);
    cairo_move_to(cr_, px(v), y_);
    cairo_line_to(cr_, px(v), y_ + h_);
    cairo_stroke(cr_);
    cairo_set_source_rgb(cr_, 0, 0, 0);
    cairo_move_to(cr_, px(v), y_ + h_);
    cairo_line_to(cr_, px(v), y_ + h_ + 5);
    cairo_stroke(cr_);
    text_at(cr_, tick_label(v, x_ticks), px(v), y_ + h_ + 8, 0.5, 0.0);
  }
  for (double v : y_ticks) {
    cairo_set_source_rgb(cr_, 0.9, 0.9, 0.9);
    cairo_move_to(cr_, x_, py(v));
    cairo_line_to(cr_, x_ + w_, py(v));
    cairo_stroke(cr_);
    cairo_set_source_rgb(cr_, 0, 0, 0);
    cairo_move_to(cr_, x_ - 5, py(v));
    cairo_line_to(cr_, x_, py(v));
    cairo_stroke(cr_);
    text_at(cr_, tick_label(v, y_ticks), x_ - 8, py(v), 1.0, 0.5);
  }
  cairo_set_source_rgb(cr_, 0, 0, 0);
  cairo_rectangle(cr_, x_, y_, w_, h_);
  cairo_stroke(cr_);
  cairo_set_font_size(cr_, 12);
  text_at(cr_, x_label, x_ + w_ / 2, y_ + h_ + 26, 0.5, 0.0);
  cairo_save(cr_);
  cairo_translate(cr_, x_ - 52, y_ + h_ / 2);
  cairo_rotate(cr_, -std::numbers::pi / 2);
  text_at(cr_, y_label, 0, 0, 0.5, 0.5);
  cairo_restore(cr_);
  cairo_select_font_face(cr_, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  text_at(cr_, heading, x_, y_ - 12, 0.0, 0.5);
  cairo_restore(cr_);
}

void Panel::curve(const std::vector<double>& x, const std::vector<double>& y, Color color, double width) {
  if (x.empty()) return;
  cairo_save(cr_);
  cairo_rectangle(cr_, x_, y_, w_, h_);
  cairo_clip(cr_);
  cairo_set_source_rgb(cr_, color.r, color.g, color.b);
  cairo_set_line_width(cr_, width);
  cairo_set_line_join(cr_, CAIRO_LINE_JOIN_ROUND);
  cairo_move_to(cr_, px(x[0]), py(y[0]));
  for (std::size_t i = 1; i < x.size() && i < y.size(); ++i) cairo_line_to(cr_, px(x[i]), py(y[i]));
  cairo_stroke(cr_);
  cairo_restore(cr_);
}

void Panel::triangle_markers(const std::vector<double>& x, const std::vector<double>& y, Color color) {
  cairo_save(cr_);
  cairo_set_source_rgb(cr_, color.r, color.g, color.b);
  for (std::size_t i = 0; i < x.size() && i < y.size(); ++i) {
    const double cx = px(x[i]), cy = py(y[i]) - 7;  // pointing down at the peak
    cairo_move_to(cr_, cx - 5, cy - 8);
    cairo_line_to(cr_, cx + 5, cy - 8);
    cairo_line_to(cr_, cx, cy);
    cairo_close_path(cr_);
    cairo_fill(cr_);
  }
  cairo_restore(cr_);
}

void Panel::vertical_line(double x, Color color, const std::string& label, int label_row) {
  if (x < xr_.lo || x > xr_.hi) return;
  cairo_save(cr_);
  cairo_set_source_rgb(cr_, color.r, color.g, color.b);
  cairo_set_line_width(cr_, 1.0);
  const double dashes[] = {4.0, 3.0};
  cairo_set_dash(cr_, dashes, 2, 0);
  cairo_move_to(cr_, px(x), y_);
  cairo_line_to(cr_, px(x), y_ + h_);
  cairo_stroke(cr_);
  if (!label.empty()) {
    cairo_set_font_size(cr_, 9);
    cairo_save(cr_);
    cairo_translate(cr_, px(x) + 3, y_ + 4 + 70 * label_row);
    cairo_rotate(cr_, std::numbers::pi / 2);
    text_at(cr_, label, 0, 0, 0.0, 1.0);
    cairo_restore(cr_);
  }
  cairo_restore(cr_);
}

void Panel::shade(double x0, double x1, Color color) {
  cairo_save(cr_);
  cairo_rectangle(cr_, x_, y_, w_, h_);
  cairo_clip(cr_);
  cairo_set_source_rgba(cr_, color.r, color.g, color.b, 0.15);
  cairo_rectangle(cr_, px(x0), y_, px(x1) - px(x0), h_);
  cairo_fill(cr_);
  cairo_restore(cr_);
}

void Panel::band(double x0, double x1, Color color) {
  constexpr double kBand_px = 8;
  cairo_save(cr_);
  cairo_rectangle(cr_, x_, y_, w_, h_);
  cairo_clip(cr_);
  cairo_set_source_rgba(cr_, color.r, color.g, color.b, 0.6);
  cairo_rectangle(cr_, px(x0), y_ + h_ - kBand_px, std::max(1.0, px(x1) - px(x0)), kBand_px);
  cairo_fill(cr_);
  cairo_restore(cr_);
}

void Panel::legend(const std::vector<LegendEntry>& entries) {
  // One row above the panel's top-right corner, so it never hides data.
  cairo_save(cr_);
  cairo_set_font_size(cr_, 11);
  constexpr double kSample = 22, kGap = 6, kSpacing = 16;
  std::vector<double> widths;
  double total = 0;
  for (const auto& entry : entries) {
    cairo_text_extents_t e;
    cairo_text_extents(cr_, entry.label.c_str(), &e);
    widths.push_back(kSample + kGap + e.x_advance);
    total += widths.back() + (widths.size() > 1 ? kSpacing : 0);
  }
  double x = x_ + w_ - total;
  const double cy = y_ - 12;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto& entry = entries[i];
    if (entry.shaded) {
      cairo_set_source_rgba(cr_, entry.color.r, entry.color.g, entry.color.b, 0.3);
      cairo_rectangle(cr_, x, cy - 6, kSample, 12);
      cairo_fill(cr_);
    } else if (entry.marker) {
      cairo_set_source_rgb(cr_, entry.color.r, entry.color.g, entry.color.b);
      cairo_move_to(cr_, x + kSample / 2 - 5, cy - 5);
      cairo_line_to(cr_, x + kSample / 2 + 5, cy - 5);
      cairo_line_to(cr_, x + kSample / 2, cy + 4);
      cairo_close_path(cr_);
      cairo_fill(cr_);
    } else {
      cairo_set_source_rgb(cr_, entry.color.r, entry.color.g, entry.color.b);
      cairo_set_line_width(cr_, 2.0);
      cairo_move_to(cr_, x, cy);
      cairo_line_to(cr_, x + kSample, cy);
      cairo_stroke(cr_);
    }
    cairo_set_source_rgb(cr_, 0, 0, 0);
    text_at(cr_, entry.label, x + kSample + kGap, cy, 0.0, 0.5);
    x += widths[i] + kSpacing;
  }
  cairo_restore(cr_);
}
}  // namespace eti::features::plot
