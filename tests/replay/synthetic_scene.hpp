#pragma once
// A constructed stand-in for the airway for view tests: a body block with a tongue ellipsoid inside it and a
// glottis ball in front of a blade-tip camera. Every mesh is closed, so the cross-section can cap each one.
#include <Eigen/Geometry>

#include "eti/geometry/mesh_builders.hpp"
#include "eti/replay/views.hpp"

namespace eti::render::test_scene {
inline const Eigen::Vector3f kBodyCap(0.85f, 0.55f, 0.5f);
inline const Eigen::Vector3f kTongueCap(0.8f, 0.1f, 0.15f);
inline const Eigen::Vector3f kGlottisRgb(0.9f, 0.8f, 0.3f);
inline const Eigen::Vector3d kBodyHalf_m(0.05, 0.03, 0.03);
inline const Eigen::Vector3d kTongueCentre_m(0.0, 0.0, 0.005);
inline const Eigen::Vector3d kTongueSemiAxes_m(0.025, 0.012, 0.01);
inline const Eigen::Vector3d kGlottisCentre_m(0.095, 0.0, 0.0);
inline constexpr double kGlottisRadius_m = 0.006;

struct Handles {
  MeshHandle body, sphere;
};

inline Handles upload(Renderer& renderer) {
  return {renderer.upload(geometry::make_box_mesh(kBodyHalf_m, 4)), renderer.upload(geometry::make_icosphere(1.0, 4))};
}

/// The tip camera 4 cm before the glottis, looking at it along +x.
inline geometry::Pose tip_camera() {
  geometry::Pose pose;
  pose.position = kGlottisCentre_m - Eigen::Vector3d(0.04, 0, 0);
  return pose;
}

inline FrameScene scene(const Handles& handles) {
  FrameScene frame;
  RenderItem body{handles.body, Eigen::Affine3d::Identity(), {}, kBodyCap, true};
  body.material.diffuse_rgb = Eigen::Vector3f(0.85f, 0.6f, 0.55f);
  RenderItem tongue{
      handles.sphere, Eigen::Translation3d(kTongueCentre_m) * Eigen::Scaling(kTongueSemiAxes_m), {}, kTongueCap, true};
  tongue.material.diffuse_rgb = Eigen::Vector3f(0.75f, 0.3f, 0.3f);
  RenderItem glottis{handles.sphere,
                     Eigen::Translation3d(kGlottisCentre_m) * Eigen::Scaling(kGlottisRadius_m),
                     {},
                     std::nullopt,
                     true};
  glottis.material.diffuse_rgb = kGlottisRgb;
  glottis.material.specular = 0.0f;
  // A wall behind the glottis, so that the scope's light cone falls on something everywhere.
  RenderItem wall{handles.body, Eigen::Translation3d(0.125, 0, 0) * Eigen::Scaling(0.1, 1.5, 1.5), {}, kBodyCap, true};
  wall.material.diffuse_rgb = Eigen::Vector3f(0.8f, 0.45f, 0.45f);
  frame.items = {body, tongue, wall, glottis};
  frame.scope_tip_camera = tip_camera();
  return frame;
}

inline ViewSettings settings() {
  ViewSettings settings;
  settings.orbit.target_m = Eigen::Vector3d(0.02, 0, 0);
  settings.orbit.distance_m = 0.25;
  settings.section.centre_m = Eigen::Vector3d(0.02, 0, 0);
  settings.section.distance_m = 0.2;
  return settings;
}
}  // namespace eti::render::test_scene
