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

// Where each node's box goes: x is the in-order leaf index (inner nodes centred over their children), y the depth row.
struct TreeLayout {
  static constexpr double column_px = 190, row_px = 120, margin = 30, box_w = 170, box_h = 54;
  const ClassificationTree& tree;
  std::vector<double> x = std::vector<double>(tree.nodes.size(), 0);
  int leaves = 0, max_depth = 0;

  explicit TreeLayout(const ClassificationTree& laid_out) : tree(laid_out) { place(0); }
  void place(int i) {
    const TreeNode& n = tree.nodes[static_cast<std::size_t>(i)];
    max_depth = std::max(max_depth, n.depth);
    if (n.leaf) {
      x[static_cast<std::size_t>(i)] = leaves++;
      return;
    }
    place(n.left);
    place(n.right);
    x[static_cast<std::size_t>(i)] = (x[static_cast<std::size_t>(n.left)] + x[static_cast<std::size_t>(n.right)]) / 2;
  }
  int width() const { return static_cast<int>(2 * margin + column_px * leaves); }
  int height() const { return static_cast<int>(2 * margin + row_px * (max_depth + 1)); }
  double cx(int i) const { return margin + column_px * (x[static_cast<std::size_t>(i)] + 0.5); }
  double cy(int i) const { return margin + row_px * tree.nodes[static_cast<std::size_t>(i)].depth + box_h / 2; }
};

// The edges from each inner node to its children, each labelled with its split rule.
void draw_edges(cairo_t* cr, const TreeLayout& layout) {
  const ClassificationTree& tree = layout.tree;
  const double box_h = TreeLayout::box_h;
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const TreeNode& n = tree.nodes[i];
    if (n.leaf) continue;
    const std::string& name = tree.feature_names[static_cast<std::size_t>(n.feature)];
    const std::string below = fmt::format("{} < {:.4g}", name, n.cut), above = fmt::format("{} >= {:.4g}", name, n.cut);
    const double parent_x = layout.cx(static_cast<int>(i)), parent_y = layout.cy(static_cast<int>(i));
    for (int side = 0; side < 2; ++side) {
      const int child = side == 0 ? n.left : n.right;
      cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
      cairo_set_line_width(cr, 1.5);
      cairo_move_to(cr, parent_x, parent_y + box_h / 2);
      cairo_line_to(cr, layout.cx(child), layout.cy(child) - box_h / 2);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.5);
      cairo_set_font_size(cr, 11);
      const bool is_below = (side == 0) == n.left_is_below;
      // Label beside the edge, on its outer side, so sibling labels never overlap.
      const std::string& label = is_below ? below : above;
      cairo_text_extents_t ext;
      cairo_text_extents(cr, label.c_str(), &ext);
      const double t = 0.6;
      const double x_edge = (1 - t) * parent_x + t * layout.cx(child);
      const double y_edge = (1 - t) * (parent_y + box_h / 2) + t * (layout.cy(child) - box_h / 2);
      cairo_move_to(cr, side == 0 ? x_edge - ext.width - ext.x_bearing - 6 : x_edge + 6, y_edge);
      cairo_show_text(cr, label.c_str());
    }
  }
}

// Each node's box: predicted score, trials and class shares, node number.
void draw_nodes(cairo_t* cr, const TreeLayout& layout) {
  const ClassificationTree& tree = layout.tree;
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const TreeNode& n = tree.nodes[i];
    const double centre_x = layout.cx(static_cast<int>(i));
    const double left = centre_x - TreeLayout::box_w / 2, top = layout.cy(static_cast<int>(i)) - TreeLayout::box_h / 2;
    cairo_rectangle(cr, left, top, TreeLayout::box_w, TreeLayout::box_h);
    if (n.leaf)
      cairo_set_source_rgb(cr, 0.88, 0.95, 0.88);
    else
      cairo_set_source_rgb(cr, 0.92, 0.92, 0.98);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 13);
    centered_text(cr, centre_x, top + 18,
                  fmt::format("score {}", tree.class_scores[static_cast<std::size_t>(n.predicted)]));
    cairo_set_font_size(cr, 11);
    std::string shares;
    for (int count : n.class_counts)
      shares += fmt::format("{}{:.0f}", shares.empty() ? "" : "/", 100.0 * count / n.trials);
    centered_text(cr, centre_x, top + 34, fmt::format("n={}  %: {}", n.trials, shares));
    centered_text(cr, centre_x, top + 48, fmt::format("node {}", n.number));
  }
}
}  // namespace

void write_tree_png(const ClassificationTree& tree, const std::filesystem::path& path) {
  if (tree.nodes.empty()) throw Error("no tree to draw");
  const TreeLayout layout(tree);
  std::unique_ptr<cairo_surface_t, SurfaceCloser> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, layout.width(), layout.height()));
  std::unique_ptr<cairo_t, ContextCloser> context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  draw_edges(cr, layout);
  draw_nodes(cr, layout);
  cairo_surface_flush(surface.get());
  write_file_atomically(path, [&](const std::filesystem::path& temp) {
    if (cairo_surface_write_to_png(surface.get(), temp.c_str()) != CAIRO_STATUS_SUCCESS)
      throw Error(fmt::format("{}: cannot write PNG", path.string()));
  });
}
}  // namespace eti::scoring
