// The tree picture: nodes on depth rows, leaves spread evenly, split rules on the edges.
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <memory>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/scoring/report.hpp"

namespace eti::scoring {
namespace {
struct SurfaceCloser {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextCloser {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

void centered_text(cairo_t* cr, double x, double y, const std::string& text) {
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, x - ext.width / 2 - ext.x_bearing, y);
  cairo_show_text(cr, text.c_str());
}
}  // namespace

void write_tree_png(const ClassificationTree& tree, const std::filesystem::path& path) {
  if (tree.nodes.empty()) throw Error("no tree to draw");
  // x position: in-order leaf index; inner nodes centred over their children.
  std::vector<double> x(tree.nodes.size(), 0);
  int leaves = 0, max_depth = 0;
  auto place = [&](auto&& self, int i) -> void {
    const TreeNode& n = tree.nodes[static_cast<std::size_t>(i)];
    max_depth = std::max(max_depth, n.depth);
    if (n.leaf) {
      x[static_cast<std::size_t>(i)] = leaves++;
      return;
    }
    self(self, n.left);
    self(self, n.right);
    x[static_cast<std::size_t>(i)] = (x[static_cast<std::size_t>(n.left)] + x[static_cast<std::size_t>(n.right)]) / 2;
  };
  place(place, 0);
  const double column_px = 190, row_px = 120, margin = 30, box_w = 170, box_h = 54;
  const int width = static_cast<int>(2 * margin + column_px * leaves);
  const int height = static_cast<int>(2 * margin + row_px * (max_depth + 1));
  std::unique_ptr<cairo_surface_t, SurfaceCloser> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height));
  std::unique_ptr<cairo_t, ContextCloser> context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  auto cx = [&](int i) { return margin + column_px * (x[static_cast<std::size_t>(i)] + 0.5); };
  auto cy = [&](int i) { return margin + row_px * tree.nodes[static_cast<std::size_t>(i)].depth + box_h / 2; };
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const TreeNode& n = tree.nodes[i];
    if (n.leaf) continue;
    const std::string& name = tree.feature_names[static_cast<std::size_t>(n.feature)];
    const std::string below = fmt::format("{} < {:.4g}", name, n.cut), above = fmt::format("{} >= {:.4g}", name, n.cut);
    for (int side = 0; side < 2; ++side) {
      const int child = side == 0 ? n.left : n.right;
      cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
      cairo_set_line_width(cr, 1.5);
      cairo_move_to(cr, cx(static_cast<int>(i)), cy(static_cast<int>(i)) + box_h / 2);
      cairo_line_to(cr, cx(child), cy(child) - box_h / 2);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.5);
      cairo_set_font_size(cr, 11);
      const bool is_below = (side == 0) == n.left_is_below;
      // Label beside the edge, on its outer side, so sibling labels never overlap.
      const std::string& label = is_below ? below : above;
      cairo_text_extents_t ext;
      cairo_text_extents(cr, label.c_str(), &ext);
      const double t = 0.6;
      const double x_edge = (1 - t) * cx(static_cast<int>(i)) + t * cx(child);
      const double y_edge = (1 - t) * (cy(static_cast<int>(i)) + box_h / 2) + t * (cy(child) - box_h / 2);
      cairo_move_to(cr, side == 0 ? x_edge - ext.width - ext.x_bearing - 6 : x_edge + 6, y_edge);
      cairo_show_text(cr, label.c_str());
    }
  }
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const TreeNode& n = tree.nodes[i];
    const double left = cx(static_cast<int>(i)) - box_w / 2, top = cy(static_cast<int>(i)) - box_h / 2;
    cairo_rectangle(cr, left, top, box_w, box_h);
    if (n.leaf)
      cairo_set_source_rgb(cr, 0.88, 0.95, 0.88);
    else
      cairo_set_source_rgb(cr, 0.92, 0.92, 0.98);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 13);
    centered_text(cr, cx(static_cast<int>(i)), top + 18,
                  fmt::format("score {}", tree.class_scores[static_cast<std::size_t>(n.predicted)]));
    cairo_set_font_size(cr, 11);
    std::string shares;
    for (int count : n.class_counts)
      shares += fmt::format("{}{:.0f}", shares.empty() ? "" : "/", 100.0 * count / n.trials);
    centered_text(cr, cx(static_cast<int>(i)), top + 34, fmt::format("n={}  %: {}", n.trials, shares));
    centered_text(cr, cx(static_cast<int>(i)), top + 48, fmt::format("node {}", n.number));
  }
  cairo_surface_flush(surface.get());
  write_file_atomically(path, [&](const std::filesystem::path& temp) {
    if (cairo_surface_write_to_png(surface.get(), temp.c_str()) != CAIRO_STATUS_SUCCESS)
      throw Error(fmt::format("{}: cannot write PNG", path.string()));
  });
}
}  // namespace eti::scoring
