#include "eti/replay/views.hpp"

#include <fmt/format.h>

#include <cmath>
#include <sstream>

#include "eti/common/error.hpp"

namespace eti::render {
namespace {
constexpr double kDegToRad = M_PI / 180.0;

void draw_items(Renderer& renderer, const FrameScene& scene, bool scope_pane) {
  for (const RenderItem& item : scene.items)
    if (!scope_pane || item.in_scope_view) renderer.draw(item.mesh, item.world_from_mesh, item.material);
}
}  // namespace

ViewKind parse_view_kind(const std::string& name) {
  if (name == "free") return ViewKind::free;
  if (name == "xsec") return ViewKind::xsec;
  if (name == "scope") return ViewKind::scope;
  if (name == "split") return ViewKind::split;
  throw Error(fmt::format("unknown view '{}' (free, xsec, scope, split)", name));
}

const char* view_kind_name(ViewKind kind) {
  switch (kind) {
    case ViewKind::free:
      return "free";
    case ViewKind::xsec:
      return "xsec";
    case ViewKind::scope:
      return "scope";
    case ViewKind::split:
      return "split";
  }
  return "?";
}

Camera OrbitCamera::camera() const {
  const double azimuth = azimuth_deg * kDegToRad, elevation = elevation_deg * kDegToRad;
  Camera camera;
  camera.target_m = target_m;
  camera.eye_m = target_m + distance_m * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                         std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  // Straight above or below, +z is along the view: use the azimuth direction as up instead.
  camera.up = Eigen::Vector3d::UnitZ();
  if (std::abs(std::cos(elevation)) < 1e-6)
    camera.up = Eigen::Vector3d(-std::cos(azimuth), -std::sin(azimuth), 0) * (elevation > 0 ? 1.0 : -1.0);
  camera.vertical_fov_deg = vertical_fov_deg;
  camera.near_m = std::max(0.001, distance_m * 0.02);
  camera.far_m = distance_m * 10.0 + 0.5;
  return camera;
}

OrbitCamera parse_orbit_camera(const std::string& text, const OrbitCamera& defaults) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string field;
  while (std::getline(stream, field, ',')) {
    try {
      size_t used = 0;
      values.push_back(std::stod(field, &used));
      if (used != field.size() || !std::isfinite(values.back())) throw std::invalid_argument(field);
    } catch (const std::exception&) {
      throw Error(fmt::format("--camera '{}': '{}' is not a number (AZ,EL,DIST[,TX,TY,TZ])", text, field));
    }
  }
  if (values.size() != 3 && values.size() != 6)
    throw Error(fmt::format("--camera '{}': expected AZ,EL,DIST or AZ,EL,DIST,TX,TY,TZ", text));
  if (values[2] <= 0) throw Error(fmt::format("--camera '{}': distance must be > 0", text));
  OrbitCamera orbit = defaults;
  orbit.azimuth_deg = values[0];
  orbit.elevation_deg = values[1];
  orbit.distance_m = values[2];
  if (values.size() == 6) orbit.target_m = Eigen::Vector3d(values[3], values[4], values[5]);
  return orbit;
}

Eigen::Vector4d CrossSection::plane() const {
  const Eigen::Vector3d n = normal.normalized();
  return Eigen::Vector4d(n.x(), n.y(), n.z(), -n.dot(point_m));
}

Camera CrossSection::camera() const {
  const Eigen::Vector3d n = normal.normalized();
  Camera camera;
  camera.target_m = centre_m - n.dot(centre_m - point_m) * n;
  camera.eye_m = camera.target_m - distance_m * n;
  camera.up = up;
  camera.vertical_fov_deg = vertical_fov_deg;
  camera.near_m = std::max(0.001, distance_m * 0.02);
  camera.far_m = distance_m * 10.0 + 0.5;
  return camera;
}

Camera ScopeCamera::camera(const geometry::Pose& world_from_tip_camera) const {
  Camera camera;
  camera.eye_m = world_from_tip_camera.position;
  camera.target_m = world_from_tip_camera.apply(Eigen::Vector3d::UnitX() * 0.05);
  camera.up = world_from_tip_camera.rotate(Eigen::Vector3d::UnitZ());
  camera.vertical_fov_deg = vertical_fov_deg;
  camera.near_m = near_m;
  camera.far_m = 1.0;
  return camera;
}

std::vector<std::pair<ViewKind, Viewport>> layout_panes(ViewKind kind, int width, int height) {
  if (kind != ViewKind::split) return {{kind, Viewport{0, 0, width, height}}};
  if (width < 3 || height < 2)
    throw Error(fmt::format("split view needs at least 3x2 pixels, not {}x{}", width, height));
  const int left = (2 * width) / 3, right = width - left, top = height / 2;
  return {{ViewKind::free, Viewport{0, 0, left, height}},
          {ViewKind::xsec, Viewport{left, 0, right, top}},
          {ViewKind::scope, Viewport{left, top, right, height - top}}};
}

std::vector<ViewPane> draw_view(Renderer& renderer, const FrameScene& scene, ViewKind kind,
                                const ViewSettings& settings) {
  std::vector<ViewPane> panes;
  for (const auto& [pane_kind, viewport] : layout_panes(kind, renderer.width(), renderer.height())) {
    ViewPane pane{pane_kind, viewport, {}};
    switch (pane_kind) {
      case ViewKind::free:
        pane.camera = settings.orbit.camera();
        renderer.begin_frame(pane.camera, settings.background_rgb, viewport);
        draw_items(renderer, scene, false);
        break;
      case ViewKind::xsec:
        pane.camera = settings.section.camera();
        renderer.begin_frame(pane.camera, settings.background_rgb, viewport);
        renderer.set_clip_plane(settings.section.plane());
        for (const RenderItem& item : scene.items) {
          renderer.draw(item.mesh, item.world_from_mesh, item.material);
          if (item.cap_rgb) renderer.draw_cap(item.mesh, item.world_from_mesh, *item.cap_rgb);
        }
        renderer.set_clip_plane(std::nullopt);
        break;
      case ViewKind::scope:
        if (scene.scope_tip_camera) {
          pane.camera = settings.scope.camera(*scene.scope_tip_camera);
          renderer.begin_frame(pane.camera, settings.scope_background_rgb, viewport, settings.scope.light);
          draw_items(renderer, scene, true);
        } else {
          renderer.begin_frame(pane.camera, settings.scope_background_rgb, viewport);
        }
        break;
      case ViewKind::split:
        break;
    }
    panes.push_back(pane);
  }
  return panes;
}
}  // namespace eti::render
