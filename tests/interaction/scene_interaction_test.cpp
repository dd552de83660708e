// The adapter on the built-in term scene: labels reach the sight line, landmarks reach the glottic opening, and the
// proxy laryngoscope stays out of the upper gums while the kinematic one is pushed into them.
#include "eti/interaction/scene_interaction.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/schema/scene.hpp"

namespace ei = eti::interaction;
namespace airway = eti::airway;

namespace {
const airway::AirwayScene& term_scene() {
  static const airway::AirwayScene scene = airway::build_airway_scene(
      eti::schema::parse_scene(eti::schema::builtin_scene_text("term-default"), "term-default"));
  return scene;
}

// A ray that starts 2 mm outside a vertex of `part` on its outward normal, in the open airway and outside every
// part (so nothing else is in between), and looks back at it.
std::pair<Eigen::Vector3d, Eigen::Vector3d> ray_onto(const airway::AirwayScene& scene, airway::Part part) {
  const auto& mesh = scene.meshes[static_cast<std::size_t>(part)].rest_mesh;
  const auto normals = eti::geometry::vertex_normals(mesh);
  for (std::size_t v = 0; v < mesh.vertices.size(); v += 7) {
    const Eigen::Vector3d origin = mesh.vertices[v] + 0.002 * normals[v];
    bool clear = scene.anatomy.lumen_signed_distance(origin) < -0.0005;
    for (int other = 0; clear && other < airway::kPartCount; ++other)
      clear = scene.anatomy.signed_distance(static_cast<airway::Part>(other), origin) > 0.0005;
    if (clear) return {origin, -normals[v]};
  }
  ADD_FAILURE() << "no clear vertex on " << airway::part_label(part);
  return {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()};
}
}  // namespace

TEST(SceneInteraction, SightLineNamesTheScenesStructures) {
  const airway::AirwayScene& scene = term_scene();
  const eti::sim::State state = eti::sim::initial_state(scene.model);
  ei::SceneInteraction interaction(scene, state);
  EXPECT_EQ(ei::SceneInteraction::label_names().size(), static_cast<std::size_t>(airway::kPartCount));
  for (airway::Part part : {airway::Part::glottis, airway::Part::uvula, airway::Part::epiglottis,
                            airway::Part::esophagus, airway::Part::tongue}) {
    const auto [origin, direction] = ray_onto(scene, part);
    const auto hit = interaction.rigid_layer().ray_cast(origin, direction, 0.01);
    ASSERT_TRUE(hit.has_value()) << airway::part_label(part);
    EXPECT_EQ(hit->label, static_cast<std::int32_t>(part)) << airway::part_label(part);
    EXPECT_STREQ(ei::structure_name(ei::structure_of_part(static_cast<airway::Part>(hit->label))),
                 ei::structure_name(ei::structure_of_part(part)));
    EXPECT_NEAR(hit->distance_m, 0.002, 5e-4);
  }
}

TEST(SceneInteraction, GlotticOpeningFromTheScenesPivots) {
  const airway::AirwayScene& scene = term_scene();
  const auto& g = scene.anatomy.landmarks.glottis_points_m;
  ei::GlottisPivots pivots{g[0], g[1], 0.5 * (g[1] + g[2])};
  const Eigen::Vector3d eye = scene.anatomy.landmarks.mouth_entry_m;
  auto opening = [&](const Eigen::Vector3d& target) {
    return ei::glottic_opening_fraction(pivots, eye, (target - eye).normalized());
  };
  EXPECT_NEAR(opening(pivots.top_m), 1.0, 1e-9);
  EXPECT_NEAR(opening(0.5 * (pivots.top_m + pivots.bottom_m)), 0.5, 1e-9);
  EXPECT_NEAR(opening(pivots.bottom_m), 0.0, 1e-9);
}

TEST(SceneInteraction, ProbesOfAFrameAreFiniteAndTheProxyFollows) {
  const airway::AirwayScene& scene = term_scene();
  eti::sim::State state = eti::sim::initial_state(scene.model);
  ei::SceneInteraction interaction(scene, state);
  const ei::Pose start = interaction.rigid_layer().kinematic_pose();
  ei::Pose target = start;
  target.position += Eigen::Vector3d(0.0, 0.0, 0.002);
  for (int i = 0; i < 10; ++i) interaction.update(state, target, 1.0 / 60.0);
  const ei::ProbeFrame frame = interaction.measure(state);
  EXPECT_TRUE(frame.blade_tip_position_m.allFinite());
  EXPECT_TRUE(std::isfinite(frame.blade_pitch_rad) && std::isfinite(frame.glottic_opening_frac));
  EXPECT_GE(frame.glottic_opening_frac, 0.0);
  EXPECT_LE(frame.glottic_opening_frac, 1.0);
  EXPECT_GE(frame.gum_force_N, 0.0);
  EXPECT_NEAR(interaction.extras().head_angle_rad, 0.0, 1e-12);  // initial pose
  EXPECT_LT(interaction.rigid_layer().max_blocking_penetration_m(), 1e-3);
}

// Either coupling measures the blade and the tube with the same function: the rigid layer's probes are the state
// probes at its blade pose plus the gums and the sight line. A blade on the oral axis inside the mouth is in it
// (the axis is turned to point toward the glottis, whatever sign its fit has), and one in front of the lips is not.
TEST(SceneInteraction, BothCouplingsMeasureTheStateProbesAlike) {
  const airway::AirwayScene& scene = term_scene();
  eti::sim::State state = eti::sim::initial_state(scene.model);
  ei::SceneInteraction interaction(scene, state);
  ei::Pose target = interaction.rigid_layer().kinematic_pose();
  target.position += Eigen::Vector3d(0.0, 0.0, 0.002);
  for (int i = 0; i < 5; ++i) interaction.update(state, target, 1.0 / 60.0);
  const ei::ProbeFrame rigid = interaction.measure(state);
  const ei::ProbeFrame direct = ei::measure_state_probes(scene, state, interaction.blade_pose_for_pbd());
  EXPECT_EQ(rigid.blade_tip_position_m, direct.blade_tip_position_m);
  EXPECT_EQ(rigid.insertion_depth_m, direct.insertion_depth_m);
  EXPECT_EQ(rigid.blade_pitch_rad, direct.blade_pitch_rad);
  EXPECT_EQ(rigid.blade_yaw_rad, direct.blade_yaw_rad);
  EXPECT_EQ(rigid.glottic_opening_frac, direct.glottic_opening_frac);
  EXPECT_EQ(rigid.ett_tip_position_m, direct.ett_tip_position_m);
  EXPECT_EQ(rigid.ett_in_mouth, direct.ett_in_mouth);
  EXPECT_TRUE(std::isnan(direct.sightline_hit_m.x()));
  EXPECT_EQ(direct.gum_force_N, 0.0);

  const airway::Landmarks landmarks = airway::current_landmarks(scene, state);
  Eigen::Vector3d into = landmarks.oral_axis.direction.normalized();
  if (into.dot(landmarks.glottis_center_m - landmarks.mouth_entry_m) < 0.0) into = -into;
  const Eigen::Vector3d tip_offset = scene.laryngoscope->tip_m;
  auto blade_with_tip_at = [&](const Eigen::Vector3d& tip) {
    ei::Pose blade = ei::Pose::identity();
    blade.position = tip - tip_offset;
    return blade;
  };
  // In the mouth past the lips; as deep as the tip is along the airway's path through the landmarks (mouth entry,
  // uvula tip, epiglottis tip, glottis, airway box).
  const Eigen::Vector3d toward_uvula = (landmarks.uvula_tip_m - landmarks.mouth_entry_m).normalized();
  ASSERT_GT(toward_uvula.dot(into), 0.0);
  const ei::ProbeFrame inside =
      ei::measure_state_probes(scene, state, blade_with_tip_at(landmarks.mouth_entry_m + 0.01 * toward_uvula));
  EXPECT_NEAR(inside.insertion_depth_m, 0.01, 1e-9);
  EXPECT_EQ(inside.blade_in_mouth, 1);
  const double to_epiglottis_m = (landmarks.uvula_tip_m - landmarks.mouth_entry_m).norm() +
                                 (landmarks.epiglottis_tip_m - landmarks.uvula_tip_m).norm();
  const ei::ProbeFrame deep = ei::measure_state_probes(scene, state, blade_with_tip_at(landmarks.epiglottis_tip_m));
  EXPECT_NEAR(deep.insertion_depth_m, to_epiglottis_m, 1e-9);
  const ei::ProbeFrame outside =
      ei::measure_state_probes(scene, state, blade_with_tip_at(landmarks.mouth_entry_m - 0.01 * into));
  EXPECT_EQ(outside.insertion_depth_m, 0.0);
  EXPECT_EQ(outside.blade_in_mouth, 0);
}

// The skinned meshes' collision copies are refitted only when the tissue moved more than the tolerance since their
// last refit (seed 5.5: the static mesh follows head, jaw or table moves), and a refit moves what the ray sees.
TEST(SceneInteraction, SoftMeshesRefitOnlyWhenTheTissueMovedBeyondTheTolerance) {
  const airway::AirwayScene& scene = term_scene();
  eti::sim::State state = eti::sim::initial_state(scene.model);
  std::uint64_t skinned = 0;
  for (const airway::RenderMesh& mesh : scene.meshes) skinned += mesh.rigid_frame < 0 ? 1 : 0;
  ASSERT_GT(skinned, 0u);
  ei::SceneInteractionSettings settings;
  settings.soft_refit_tolerance_m = 1e-3;
  ei::SceneInteraction interaction(scene, state, settings);
  EXPECT_EQ(interaction.soft_mesh_refits(), skinned) << "the constructor places every mesh once";
  const ei::Pose scope = interaction.rigid_layer().kinematic_pose();
  for (int i = 0; i < 3; ++i) interaction.update(state, scope, 1.0 / 60.0);
  EXPECT_EQ(interaction.soft_mesh_updates(), 4 * skinned);
  EXPECT_EQ(interaction.soft_mesh_refits(), skinned) << "nothing moved: no refit";

  // Shift every particle 3 mm away from a ray looking at the tongue: the skinned meshes translate rigidly by 3 mm.
  const auto [origin, direction] = ray_onto(scene, airway::Part::tongue);
  const auto before = interaction.rigid_layer().ray_cast(origin, direction, 0.02);
  ASSERT_TRUE(before.has_value());
  EXPECT_NEAR(before->distance_m, 0.002, 5e-4);
  auto shift = [&](double distance_m) {
    for (Eigen::Vector3d& p : state.positions_m) p += distance_m * direction;
    interaction.update(state, scope, 1.0 / 60.0);
  };
  shift(0.003);
  EXPECT_EQ(interaction.soft_mesh_refits(), 2 * skinned) << "3 mm > 1 mm: every skinned mesh refits";
  const auto after = interaction.rigid_layer().ray_cast(origin, direction, 0.02);
  ASSERT_TRUE(after.has_value());
  EXPECT_NEAR(after->distance_m, before->distance_m + 0.003, 1e-5);
  shift(0.0005);
  EXPECT_EQ(interaction.soft_mesh_refits(), 2 * skinned) << "0.5 mm since the last refit: within the tolerance";
  shift(0.0006);
  EXPECT_EQ(interaction.soft_mesh_refits(), 3 * skinned) << "1.1 mm since the last refit";

  // Turns (the tissue rotated about the tongue's centre, the clusters with it): which meshes refit is what skinning
  // every mesh and comparing with its vertices at the last refit says, though most updates skip the skinning.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : state.positions_m) centre += p;
  centre /= static_cast<double>(state.positions_m.size());
  std::vector<std::vector<Eigen::Vector3d>> at_refit(scene.meshes.size());
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) airway::pose_render_mesh(scene, state, m, at_refit[m]);
  for (const double angle_rad : {0.002, 0.004, 0.008, 0.016}) {
    const Eigen::Quaterniond turn(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d(0.2, 1.0, 0.3).normalized()));
    eti::sim::State turned = state;
    for (Eigen::Vector3d& p : turned.positions_m) p = centre + turn * (p - centre);
    for (Eigen::Quaterniond& q : turned.cluster_rotations) q = turn * q;
    std::uint64_t expected = interaction.soft_mesh_refits();
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
      if (scene.meshes[m].rigid_frame >= 0) continue;
      std::vector<Eigen::Vector3d> now;
      airway::pose_render_mesh(scene, turned, m, now);
      double moved_m = 0.0;
      for (std::size_t v = 0; v < now.size(); ++v) moved_m = std::max(moved_m, (now[v] - at_refit[m][v]).norm());
      if (moved_m > settings.soft_refit_tolerance_m) {
        ++expected;
        at_refit[m] = now;
      }
    }
    interaction.update(turned, scope, 1.0 / 60.0);
    EXPECT_EQ(interaction.soft_mesh_refits(), expected) << "turned " << angle_rad << " rad";
  }
  EXPECT_GT(interaction.soft_mesh_refits(), 3 * skinned);  // the turns did refit some meshes, not all at once

  settings.soft_refit_tolerance_m = 0.0;
  ei::SceneInteraction every_frame(scene, state, settings);
  every_frame.update(state, scope, 1.0 / 60.0);
  EXPECT_EQ(every_frame.soft_mesh_refits(), 2 * skinned) << "tolerance 0 refits at every update";
  settings.soft_refit_tolerance_m = -1.0;
  EXPECT_THROW(ei::SceneInteraction rejected(scene, state, settings), eti::Error);
}
