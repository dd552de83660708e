#pragma once
// The views of a replayed frame (seed 5.7, fig. 5.1): a free 3D view from orbit parameters, a cross-section with
// capped cuts coloured per tissue, the video laryngoscope's view from the blade-tip camera with its light, and the
// split layout of all three. A view draws a FrameScene (meshes placed for one frame) with a Renderer.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"
#include "eti/replay/renderer.hpp"

namespace eti::render {

enum class ViewKind { free, xsec, scope, split };
/// "free" | "xsec" | "scope" | "split"; throws eti::Error otherwise.
ViewKind parse_view_kind(const std::string& name);
const char* view_kind_name(ViewKind kind);

/// A camera circling `target_m`: azimuth about +z from +x toward +y, elevation above the x-y plane.
struct OrbitCamera {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  double azimuth_deg = -60.0;
  double elevation_deg = 30.0;
  double distance_m = 0.25;
  double vertical_fov_deg = 40.0;
  Camera camera() const;
};
/// "AZ,EL,DIST" or "AZ,EL,DIST,TX,TY,TZ" (degrees, metres); throws eti::Error otherwise.
OrbitCamera parse_orbit_camera(const std::string& text, const OrbitCamera& defaults = {});

/// The cut: keeps the half space on the side `normal` points to; the camera looks at it from the removed side.
/// Default: the mid-sagittal plane (y = 0 in the anatomy frame: x cranial, y left, z anterior), left half kept.
struct CrossSection {
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();  // what the camera aims at (projected onto the plane)
  double distance_m = 0.25;
  double vertical_fov_deg = 40.0;
  Eigen::Vector4d plane() const;  // (n, d) with n.x + d >= 0 kept
  Camera camera() const;
};

/// The video laryngoscope: a camera and spot light at the blade tip looking along the tip frame's +x, with +z of
/// the frame up in the image (the handle side).
struct ScopeCamera {
  double vertical_fov_deg = 70.0;
  double near_m = 0.001;
  Lighting light{true, 28.0, 45.0, 0.03, 0.04f};
  Camera camera(const geometry::Pose& world_from_tip_camera) const;
};

/// One mesh placed for the frame. Closed meshes with a cap colour are capped in the cross-section.
struct RenderItem {
  MeshHandle mesh;
  Eigen::Affine3d world_from_mesh = Eigen::Affine3d::Identity();
  Material material;
  std::optional<Eigen::Vector3f> cap_rgb;
  bool in_scope_view = true;  // the laryngoscope itself is not seen by its own camera
};

struct FrameScene {
  std::vector<RenderItem> items;  // drawn in order; enclosing tissue before what it encloses (cap priority)
  std::optional<geometry::Pose> scope_tip_camera;  // world pose of the tip camera; no scope view without it
};

struct ViewSettings {
  OrbitCamera orbit;
  CrossSection section;
  ScopeCamera scope;
  Eigen::Vector3f background_rgb{0.12f, 0.13f, 0.16f};
  Eigen::Vector3f scope_background_rgb{0.0f, 0.0f, 0.0f};
};

/// A drawn pane: where it is in the image and through which camera (overlays project with these).
struct ViewPane {
  ViewKind kind = ViewKind::free;
  Viewport viewport;
  Camera camera;
};

/// Pane rectangles of a view in a `width` x `height` image. Split (fig. 5.1): the free view takes the left two
/// thirds; the cross-section (top) and the scope view (bottom) share the right third.
std::vector<std::pair<ViewKind, Viewport>> layout_panes(ViewKind kind, int width, int height);

/// Draws `scene` as `kind` into the renderer's image and returns the panes. A scope pane without a scope pose is
/// cleared to the scope background (nothing to see). Read the pixels afterwards.
std::vector<ViewPane> draw_view(Renderer& renderer, const FrameScene& scene, ViewKind kind,
                                const ViewSettings& settings);
}  // namespace eti::render
