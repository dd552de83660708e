// Error against run time (and against n*k solver sweeps) on log-log axes, with the points labelled (n,k), the
// substep and iteration curves of each method and the Pareto front. Drawn with cairo, written atomically.
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>

#include "eti/bench/sweep.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"

namespace eti::bench {
namespace {
struct Color {
  double r, g, b;
};
struct SurfaceFree {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextFree {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

double safe_log10(double v) { return std::log10(std::max(v, 1e-16)); }

struct LogPanel {
  cairo_t* cr;
  double x, y, w, h;
  double x0, x1, y0, y1;  // decades
  double px(double v) const { return x + (safe_log10(v) - x0) / (x1 - x0) * w; }
  double py(double v) const { return y + h - (safe_log10(v) - y0) / (y1 - y0) * h; }

  void axes(const std::string& x_label, const std::string& y_label) const {
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, x, y, w, h);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 11);
    for (int d = static_cast<int>(std::ceil(x0)); d <= static_cast<int>(std::floor(x1)); ++d) {
      const double X = x + (d - x0) / (x1 - x0) * w;
      cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
      cairo_move_to(cr, X, y);
      cairo_line_to(cr, X, y + h);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, 0, 0, 0);
      cairo_move_to(cr, X - 12, y + h + 15);
      cairo_show_text(cr, fmt::format("1e{}", d).c_str());
    }
    for (int d = static_cast<int>(std::ceil(y0)); d <= static_cast<int>(std::floor(y1)); ++d) {
      const double Y = y + h - (d - y0) / (y1 - y0) * h;
      cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
      cairo_move_to(cr, x, Y);
      cairo_line_to(cr, x + w, Y);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, 0, 0, 0);
      cairo_move_to(cr, x - 40, Y + 4);
      cairo_show_text(cr, fmt::format("1e{}", d).c_str());
    }
    cairo_set_font_size(cr, 12);
    cairo_move_to(cr, x + w / 2 - 40, y + h + 34);
    cairo_show_text(cr, x_label.c_str());
    cairo_save(cr);
    cairo_move_to(cr, x - 48, y + h / 2 + 60);
    cairo_rotate(cr, -M_PI / 2);
    cairo_show_text(cr, y_label.c_str());
    cairo_restore(cr);
  }
};

struct Family {
  Method method;
  bool substeps;  // the n curve (k = 1) or the k curve (n = 1)
  Color color;
  std::string label;
};

void draw_panel(const LogPanel& panel, const SweepResult& result, const std::function<double(const SweepPoint&)>& xv,
                const std::vector<Family>& families) {
  cairo_t* cr = panel.cr;
  for (const auto& family : families) {
    std::vector<const SweepPoint*> curve;
    for (const auto& p : result.points)
      if (p.point.method == family.method && (family.substeps ? p.point.iterations == 1 : p.point.substeps == 1))
        curve.push_back(&p);
    if (curve.empty()) continue;
    cairo_set_source_rgb(cr, family.color.r, family.color.g, family.color.b);
    cairo_set_line_width(cr, 1.5);
    for (std::size_t i = 0; i < curve.size(); ++i) {
      const double X = panel.px(xv(*curve[i])), Y = panel.py(curve[i]->error);
      if (i == 0)
        cairo_move_to(cr, X, Y);
      else
        cairo_line_to(cr, X, Y);
    }
    cairo_stroke(cr);
    cairo_set_font_size(cr, 9);
    for (const auto* p : curve) {
      const double X = panel.px(xv(*p)), Y = panel.py(p->error);
      cairo_arc(cr, X, Y, 3.5, 0, 2 * M_PI);
      cairo_fill(cr);
      cairo_move_to(cr, X + 5, Y + (family.substeps ? -5 : 12));
      cairo_show_text(cr, fmt::format("({},{})", p->point.substeps, p->point.iterations).c_str());
    }
  }
  // Pareto front of each method: a dashed black polyline through its non-dominated points, by time.
  for (const Method method : {Method::xpbd, Method::pbd}) {
    std::vector<const SweepPoint*> front;
    for (const auto& p : result.points)
      if (p.pareto && p.point.method == method) front.push_back(&p);
    if (front.size() < 1) continue;
    std::sort(front.begin(), front.end(),
              [](const SweepPoint* a, const SweepPoint* b) { return a->median_ms_per_frame < b->median_ms_per_frame; });
    cairo_set_source_rgb(cr, 0, 0, 0);
    const double dash[] = {5.0, 3.0};
    cairo_set_dash(cr, dash, method == Method::xpbd ? 2 : 0, 0);
    cairo_set_line_width(cr, 1.0);
    for (std::size_t i = 0; i < front.size(); ++i) {
      const double X = panel.px(xv(*front[i])), Y = panel.py(front[i]->error);
      cairo_arc(cr, X, Y, 6.0, 0, 2 * M_PI);
      cairo_stroke(cr);
    }
    for (std::size_t i = 0; i < front.size(); ++i) {
      const double X = panel.px(xv(*front[i])), Y = panel.py(front[i]->error);
      if (i == 0)
        cairo_move_to(cr, X, Y);
      else
        cairo_line_to(cr, X, Y);
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
}
}  // namespace

void write_plot(const SweepResult& result, const std::filesystem::path& path) {
  if (result.points.empty()) throw Error("bench accuracy: nothing to plot for " + result.problem.id);
  constexpr int width = 1400, height = 620;
  std::unique_ptr<cairo_surface_t, SurfaceFree> surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height));
  std::unique_ptr<cairo_t, ContextFree> context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_font_size(cr, 15);
  cairo_move_to(cr, 60, 26);
  cairo_show_text(cr, result.problem.title.c_str());

  double e_lo = 1e300, e_hi = 0, t_lo = 1e300, t_hi = 0, s_hi = 1;
  for (const auto& p : result.points) {
    e_lo = std::min(e_lo, std::max(p.error, 1e-16));
    e_hi = std::max(e_hi, std::max(p.error, 1e-16));
    t_lo = std::min(t_lo, std::max(p.median_ms_per_frame, 1e-6));
    t_hi = std::max(t_hi, std::max(p.median_ms_per_frame, 1e-6));
    s_hi = std::max<double>(s_hi, p.sweeps);
  }
  const double ey0 = std::floor(safe_log10(e_lo) - 0.1), ey1 = std::ceil(safe_log10(e_hi) + 0.1);
  const double tx0 = std::floor(safe_log10(t_lo) * 4) / 4 - 0.15, tx1 = std::ceil(safe_log10(t_hi) * 4) / 4 + 0.3;
  const double sx1 = safe_log10(s_hi) + 0.35;
  const std::vector<Family> families{{Method::xpbd, true, {0.1, 0.35, 0.85}, "XPBD substeps n (k=1)"},
                                     {Method::xpbd, false, {0.85, 0.15, 0.1}, "XPBD iterations k (n=1)"},
                                     {Method::pbd, true, {0.45, 0.75, 1.0}, "PBD substeps n (k=1)"},
                                     {Method::pbd, false, {1.0, 0.65, 0.3}, "PBD iterations k (n=1)"}};
  const LogPanel left{cr, 80, 50, 560, 480, tx0, tx1, ey0, ey1};
  left.axes("median wall ms per frame (log)", result.problem.error_name);
  draw_panel(
      left, result, [](const SweepPoint& p) { return std::max(p.median_ms_per_frame, 1e-6); }, families);
  const LogPanel right{cr, 780, 50, 560, 480, -0.15, sx1, ey0, ey1};
  right.axes("solver sweeps n*k per frame (log)", result.problem.error_name);
  draw_panel(
      right, result, [](const SweepPoint& p) { return static_cast<double>(p.sweeps); }, families);
  // Legend.
  cairo_set_font_size(cr, 12);
  double lx = 80;
  for (const auto& family : families) {
    if (family.method == Method::pbd && !result.problem.has_pbd_variant) continue;
    cairo_set_source_rgb(cr, family.color.r, family.color.g, family.color.b);
    cairo_arc(cr, lx, 588, 4, 0, 2 * M_PI);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, lx + 8, 592);
    cairo_show_text(cr, family.label.c_str());
    lx += 240;
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_move_to(cr, lx, 592);
  cairo_show_text(cr, "circled + dashed: Pareto front (XPBD dashed, PBD solid)");
  cairo_surface_flush(surface.get());
  write_file_atomically(path, [&](const std::filesystem::path& temp) {
    if (cairo_surface_write_to_png(surface.get(), temp.c_str()) != CAIRO_STATUS_SUCCESS)
      throw Error("bench accuracy: cannot write " + path.string());
  });
}
}  // namespace eti::bench
