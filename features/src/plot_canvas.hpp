#pragma once
// A minimal line-chart layer over cairo: panels with axes, "nice" ticks, labels, curves, markers, vertical event
// lines and a legend. Internal to the features plots.
#include <cairo.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace eti::features::plot {

struct Color {
  double r, g, b;
};

struct Range {
  double lo = 0.0, hi = 1.0;
};

/// Round tick values covering [lo, hi] (steps of 1, 2 or 5 times a power of ten), about `target` of them.
std::vector<double> nice_ticks(Range range, int target = 6);
/// The range padded by 5% and widened when degenerate.
Range padded_range(double lo, double hi);

class Canvas {
 public:
  Canvas(int width_px, int height_px);
  cairo_t* cr() const { return cr_.get(); }
  /// Writes the PNG atomically.
  void save_png(const std::filesystem::path& path) const;
  void title(const std::string& text);

 private:
  struct SurfaceFree {
    void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
  };
  struct ContextFree {
    void operator()(cairo_t* c) const { cairo_destroy(c); }
  };
  std::unique_ptr<cairo_surface_t, SurfaceFree> surface_;
  std::unique_ptr<cairo_t, ContextFree> cr_;
  int width_px_;
};

struct LegendEntry {
  std::string label;
  Color color;
  bool marker = false;  // a marker instead of a line sample
  bool shaded = false;  // a shaded box (intervals)
};

/// One chart area at (x, y, w, h) pixels on the canvas with data ranges for its axes.
class Panel {
 public:
  Panel(const Canvas& canvas, double x, double y, double w, double h, Range x_range, Range y_range);
  void axes(const std::string& x_label, const std::string& y_label, const std::string& heading);
  void curve(const std::vector<double>& x, const std::vector<double>& y, Color color, double width = 1.2);
  void triangle_markers(const std::vector<double>& x, const std::vector<double>& y, Color color);
  void vertical_line(double x, Color color, const std::string& label, int label_row);
  void shade(double x0, double x1, Color color);
  void legend(const std::vector<LegendEntry>& entries);
  /// A band along the panel's bottom edge from x0 to x1 (intervals that would hide the data if shaded full height).
  void band(double x0, double x1, Color color);

 private:
  double px(double x) const;
  double py(double y) const;
  cairo_t* cr_;
  double x_, y_, w_, h_;
  Range xr_, yr_;
};
}  // namespace eti::features::plot
