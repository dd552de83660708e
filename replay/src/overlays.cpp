#include "eti/replay/overlays.hpp"

#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <sstream>

#include "eti/common/error.hpp"

namespace eti::render {
namespace {
struct SurfaceDeleter {
  void operator()(cairo_surface_t* surface) const { cairo_surface_destroy(surface); }
};
struct ContextDeleter {
  void operator()(cairo_t* cr) const { cairo_destroy(cr); }
};

// Overlay colours are given in linear RGB like materials; cairo draws display (gamma 1/2.2) values.
void set_colour(cairo_t* cr, const Eigen::Vector3f& linear, double alpha = 1.0) {
  auto g = [](float c) { return std::pow(std::clamp(static_cast<double>(c), 0.0, 1.0), 1 / 2.2); };
  cairo_set_source_rgba(cr, g(linear.x()), g(linear.y()), g(linear.z()), alpha);
}

class Painter {
 public:
  Painter(cairo_t* cr, std::vector<DrawnText>& texts) : cr_(cr), texts_(texts) {}
  // Text with a dark outline so it reads on any background; (x, y) is the baseline start, moved in as far as it takes
  // for the whole text to lie inside the pane drawn into (a label next to a point near an edge is never clipped).
  void text(const std::string& value, double x, double y, const Eigen::Vector3f& rgb, double size = 12) {
    double left = 0, top = 0, right = 0, bottom = 0;
    cairo_clip_extents(cr_, &left, &top, &right, &bottom);  // the pane drawn into (or the whole image)
    x = std::clamp(x, left + 2.0, std::max(left + 2.0, right - text_width(value, size) - 2.0));
    y = std::clamp(y, top + size + 1.0, std::max(top + size + 1.0, bottom - 3.0));
    cairo_set_font_size(cr_, size);
    cairo_move_to(cr_, x, y);
    cairo_text_path(cr_, value.c_str());
    cairo_set_source_rgba(cr_, 0, 0, 0, 0.8);
    cairo_set_line_width(cr_, 2.5);
    cairo_stroke(cr_);
    cairo_move_to(cr_, x, y);
    set_colour(cr_, rgb);
    cairo_show_text(cr_, value.c_str());
    texts_.push_back({value, x, y, rgb});
  }
  double text_width(const std::string& value, double size = 12) {
    cairo_set_font_size(cr_, size);
    cairo_text_extents_t extents;
    cairo_text_extents(cr_, value.c_str(), &extents);
    return extents.x_advance;
  }
  cairo_t* cr() const { return cr_; }

 private:
  cairo_t* cr_;
  std::vector<DrawnText>& texts_;
};

const Eigen::Vector3f kWhite(1, 1, 1);
const Eigen::Vector3f kYellow(1.0f, 0.85f, 0.1f);

void draw_axes(Painter& painter, const ViewPane& pane, const std::vector<OverlayAxis>& axes) {
  const std::array<Eigen::Vector3f, 3> colours = {Eigen::Vector3f(0.2f, 0.6f, 1.0f), Eigen::Vector3f(1.0f, 0.5f, 0.1f),
                                                  Eigen::Vector3f(0.8f, 0.2f, 1.0f)};
  for (size_t i = 0; i < axes.size(); ++i) {
    const OverlayAxis& axis = axes[i];
    const auto a = project_to_pixel(pane.camera, pane.viewport, axis.pivot_m - axis.half_length_m * axis.direction);
    const auto b = project_to_pixel(pane.camera, pane.viewport, axis.pivot_m + axis.half_length_m * axis.direction);
    if (!a || !b) continue;
    const Eigen::Vector3f& colour = colours[i % colours.size()];
    set_colour(painter.cr(), colour);
    cairo_set_line_width(painter.cr(), 2.0);
    cairo_move_to(painter.cr(), a->x(), a->y());
    cairo_line_to(painter.cr(), b->x(), b->y());
    cairo_stroke(painter.cr());
    painter.text(axis.name + " axis", b->x() + 3, b->y(), colour, 10);
  }
}

void draw_trajectory(Painter& painter, const ViewPane& pane, const std::vector<Eigen::Vector3d>& points) {
  cairo_t* cr = painter.cr();
  set_colour(cr, kYellow, 0.9);
  cairo_set_line_width(cr, 1.5);
  bool drawing = false;
  for (const Eigen::Vector3d& point : points) {
    const auto pixel = project_to_pixel(pane.camera, pane.viewport, point);
    if (!pixel || !point.allFinite()) {
      drawing = false;
      continue;
    }
    if (drawing)
      cairo_line_to(cr, pixel->x(), pixel->y());
    else
      cairo_move_to(cr, pixel->x(), pixel->y());
    drawing = true;
  }
  cairo_stroke(cr);
}

void disc(cairo_t* cr, const Eigen::Vector2d& centre, double radius, const Eigen::Vector3f& rgb) {
  cairo_new_sub_path(cr);
  cairo_arc(cr, centre.x(), centre.y(), radius, 0, 2 * M_PI);
  set_colour(cr, rgb);
  cairo_fill(cr);
}

void draw_pane_overlays(Painter& painter, const ViewPane& pane, const OverlayFrame& frame,
                        const OverlayToggles& toggles) {
  cairo_t* cr = painter.cr();
  cairo_save(cr);
  cairo_rectangle(cr, pane.viewport.x, pane.viewport.y, pane.viewport.width, pane.viewport.height);
  cairo_clip(cr);
  if (pane.kind == ViewKind::scope) {
    // The sight line is the scope camera's axis: the laser dot is the image centre.
    if (toggles.laser && frame.sightline_hit_m) {
      const Eigen::Vector2d centre(pane.viewport.x + pane.viewport.width / 2.0,
                                   pane.viewport.y + pane.viewport.height / 2.0);
      disc(cr, centre, 3.0, laser_dot_rgb(frame.sightline_label));
      if (!frame.sightline_label.empty())
        painter.text(frame.sightline_label, centre.x() + 6, centre.y() - 6, laser_dot_rgb(frame.sightline_label));
    }
    cairo_restore(cr);
    return;
  }
  if (toggles.axes) draw_axes(painter, pane, frame.axes);
  if (toggles.trajectory && frame.trajectory_m.size() >= 2) draw_trajectory(painter, pane, frame.trajectory_m);
  if (toggles.gum_force && frame.gum_force_N && frame.upper_gum_m) {
    if (const auto pixel = project_to_pixel(pane.camera, pane.viewport, *frame.upper_gum_m)) {
      const Eigen::Vector3f colour = gum_force_rgb(*frame.gum_force_N, frame.gum_force_excessive_N);
      disc(cr, *pixel, 6.0, colour);
      painter.text(fmt::format("gum {:.1f} N", *frame.gum_force_N), pixel->x() + 9, pixel->y() + 4, colour);
    }
  }
  if (toggles.laser && frame.sightline_hit_m && frame.sightline_hit_m->allFinite()) {
    if (const auto pixel = project_to_pixel(pane.camera, pane.viewport, *frame.sightline_hit_m)) {
      const Eigen::Vector3f colour = laser_dot_rgb(frame.sightline_label);
      disc(cr, *pixel, 3.5, colour);
      if (!frame.sightline_label.empty()) painter.text(frame.sightline_label, pixel->x() + 6, pixel->y() - 6, colour);
    }
  }
  if (toggles.glottic_opening && frame.glottic_opening_frac && pane.kind == ViewKind::free) {
    const std::string text = fmt::format("{:.0f}% glottic opening", 100.0 * *frame.glottic_opening_frac);
    std::optional<Eigen::Vector2d> at;
    if (frame.handle_m) at = project_to_pixel(pane.camera, pane.viewport, *frame.handle_m);
    if (!at) at = Eigen::Vector2d(pane.viewport.x + 8, pane.viewport.y + pane.viewport.height - 26);
    painter.text(text, at->x() + 6, at->y(), kWhite);
  }
  cairo_restore(cr);
}
}  // namespace

OverlayToggles parse_overlay_toggles(const std::string& text) {
  OverlayToggles on;
  if (text == "all") return on;
  OverlayToggles off{false, false, false, false, false, false, false, false};
  if (text == "none" || text.empty()) return off;
  std::stringstream stream(text);
  std::string name;
  while (std::getline(stream, name, ',')) {
    if (name == "axes")
      off.axes = true;
    else if (name == "gum")
      off.gum_force = true;
    else if (name == "laser")
      off.laser = true;
    else if (name == "glottis")
      off.glottic_opening = true;
    else if (name == "timer")
      off.timer = true;
    else if (name == "outcome")
      off.outcome = true;
    else if (name == "trajectory")
      off.trajectory = true;
    else if (name == "captions")
      off.captions = true;
    else
      throw Error(fmt::format(
          "unknown overlay '{}' (all, none, or axes,gum,laser,glottis,timer,outcome,trajectory,captions)", name));
  }
  return off;
}

Eigen::Vector3f gum_force_rgb(double force_N, double excessive_N) {
  const double share = excessive_N > 0 ? std::clamp(force_N / excessive_N, 0.0, 1.0) : 1.0;
  return Eigen::Vector3f(static_cast<float>(share), static_cast<float>(1.0 - share), 0.0f);
}

Eigen::Vector3f laser_dot_rgb(const std::string& label) {
  return label == "glottis" ? Eigen::Vector3f(0, 1, 0) : Eigen::Vector3f(1, 0, 0);
}

std::vector<DrawnText> draw_overlays(Image& image, const std::vector<ViewPane>& panes, const OverlayFrame& frame,
                                     const OverlayToggles& toggles) {
  std::vector<DrawnText> texts;
  const int stride = cairo_format_stride_for_width(CAIRO_FORMAT_ARGB32, image.width);
  std::vector<unsigned char> pixels(static_cast<size_t>(stride) * image.height);
  // RGBA bytes -> cairo's native-endian 0xAARRGGBB (opaque frames, so premultiplied = straight).
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      const std::uint32_t argb =
          (std::uint32_t{p[3]} << 24) | (std::uint32_t{p[0]} << 16) | (std::uint32_t{p[1]} << 8) | p[2];
      std::memcpy(&pixels[static_cast<size_t>(y) * stride + 4 * x], &argb, 4);
    }
  {
    std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface(
        cairo_image_surface_create_for_data(pixels.data(), CAIRO_FORMAT_ARGB32, image.width, image.height, stride));
    std::unique_ptr<cairo_t, ContextDeleter> context(cairo_create(surface.get()));
    cairo_t* cr = context.get();
    if (cairo_status(cr) != CAIRO_STATUS_SUCCESS) throw Error("overlays: cannot create a cairo context");
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    Painter painter(cr, texts);
    for (const ViewPane& pane : panes) draw_pane_overlays(painter, pane, frame, toggles);
    if (toggles.timer) painter.text(fmt::format("t = {:.2f} s", frame.time_s), 8, 18, kWhite, 13);
    if (toggles.captions) {
      double y = 18;
      for (const std::string& caption : frame.captions) {
        painter.text(caption, image.width - 8 - painter.text_width(caption, 12), y, kWhite, 12);
        y += 16;
      }
    }
    if (toggles.outcome && !frame.outcome_message.empty()) {
      const double width = painter.text_width(frame.outcome_message, 16);
      painter.text(frame.outcome_message, (image.width - width) / 2, image.height - 14, kYellow, 16);
    }
    cairo_surface_flush(surface.get());
  }
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      std::uint32_t argb = 0;
      std::memcpy(&argb, &pixels[static_cast<size_t>(y) * stride + 4 * x], 4);
      std::uint8_t* p = &image.rgba[4 * (static_cast<size_t>(y) * image.width + x)];
      p[0] = static_cast<std::uint8_t>(argb >> 16);
      p[1] = static_cast<std::uint8_t>(argb >> 8);
      p[2] = static_cast<std::uint8_t>(argb);
      p[3] = 255;
    }
  return texts;
}
}  // namespace eti::render
