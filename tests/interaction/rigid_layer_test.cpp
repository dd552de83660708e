#include "eti/interaction/rigid_layer.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <iostream>

#include "eti/common/error.hpp"
#include "instrument_fixture.hpp"

namespace ei = eti::interaction;
using ei::Pose;
using ei::testing::bone_block;
using ei::testing::depth_below_plane;
using ei::testing::laryngoscope_capsules;
using ei::testing::pose_at;

namespace {
constexpr double frame_s = 1.0 / 60.0;
// Kinematic blade height whose lowest capsule point is `depth` below the bone surface (blade bottom = y - 4 mm).
double height_for_depth(double depth_m) { return 0.004 - depth_m; }

struct PressResult {
  double max_kinematic_depth_m = 0.0;
  double max_proxy_depth_m = 0.0;
  double final_proxy_depth_m = 0.0;
  double final_proxy_height_m = 0.0;
  double max_reported_penetration_m = 0.0;
  std::size_t final_contacts = 0;
};

// Lowers the kinematic laryngoscope from 2 cm above the bone to `depth_m` inside it over 0.3 s, then holds for 0.5 s.
PressResult press_into_bone(ei::RigidLayer& layer, double depth_m = 0.01) {
  const auto capsules = laryngoscope_capsules();
  PressResult result;
  const double start = 0.02, end = height_for_depth(depth_m);
  for (int frame = 1; frame <= 48; ++frame) {
    const double alpha = std::min(1.0, frame / 18.0);
    layer.set_kinematic_target(pose_at(Eigen::Vector3d(0, start + alpha * (end - start), 0)));
    layer.step(frame_s);
    result.max_kinematic_depth_m =
        std::max(result.max_kinematic_depth_m, depth_below_plane(capsules, layer.kinematic_pose()));
    result.max_proxy_depth_m = std::max(result.max_proxy_depth_m, depth_below_plane(capsules, layer.proxy_pose()));
    result.max_reported_penetration_m = std::max(result.max_reported_penetration_m, layer.max_blocking_penetration_m());
  }
  result.final_proxy_depth_m = depth_below_plane(capsules, layer.proxy_pose());
  result.final_proxy_height_m = layer.proxy_pose().position.y();
  result.final_contacts = layer.contacts().size();
  return result;
}
}  // namespace

TEST(RigidLayer, ProxyStaysOutsideBoneWhileTheKinematicBladeIsOneCentimetreInside) {
  ei::RigidLayerSettings settings;
  ei::RigidLayer layer(laryngoscope_capsules(), settings, pose_at(Eigen::Vector3d(0, 0.02, 0)));
  layer.add_static_mesh(bone_block(), ei::MeshRole::blocking, "bones");
  const PressResult result = press_into_bone(layer);
  EXPECT_NEAR(result.max_kinematic_depth_m, 0.01, 1e-9);
  std::cout << "kinematic depth " << result.max_kinematic_depth_m << " m, proxy max depth " << result.max_proxy_depth_m
            << " m, final " << result.final_proxy_depth_m << " m\n";
  EXPECT_LT(result.max_proxy_depth_m, settings.allowed_penetration_m);
  EXPECT_LT(result.max_reported_penetration_m, settings.allowed_penetration_m);
  // It rests on the surface (not held off it): the blade bottom within the allowed depth of y = 0.
  EXPECT_NEAR(result.final_proxy_height_m, 0.004, settings.allowed_penetration_m);
  EXPECT_GT(result.final_contacts, 0u);
  for (const ei::RigidContact& contact : layer.contacts()) {
    EXPECT_EQ(contact.mesh, 0);
    EXPECT_GT(contact.normal.y(), 0.99);  // from the bone towards the proxy
    EXPECT_NEAR(contact.point_on_mesh_m.y(), 0.0, 1e-5);
    EXPECT_GE(contact.capsule, 0);
    EXPECT_LT(contact.capsule, 3);
  }
  // The last non-colliding pose is where the PBD blade goes: outside the bone.
  EXPECT_LT(depth_below_plane(laryngoscope_capsules(), layer.last_non_colliding_proxy_pose()),
            settings.allowed_penetration_m);
}

// Triangle meshes are surfaces: a contact depth means something while a capsule straddles the surface, so these
// press 3 mm (the blade's 4 mm radius keeps its axis outside).
TEST(RigidLayer, SensingMeshesReportContactsButDoNotPush) {
  ei::RigidLayer layer(laryngoscope_capsules(), {}, pose_at(Eigen::Vector3d(0, 0.02, 0)));
  layer.add_static_mesh(bone_block(), ei::MeshRole::sensing, "gums");
  const PressResult result = press_into_bone(layer, 0.003);
  EXPECT_NEAR(result.final_proxy_depth_m, 0.003, 1e-4);  // follows the kinematic one in
  EXPECT_EQ(layer.max_blocking_penetration_m(), 0.0);
  ASSERT_GT(layer.contacts().size(), 0u);
  double deepest = 0.0;
  for (const auto& contact : layer.contacts()) deepest = std::max(deepest, -contact.distance_m);
  EXPECT_NEAR(deepest, result.final_proxy_depth_m, 1e-3);
}

TEST(RigidLayer, DirectCouplingPlacesTheProxyAtTheKinematicPose) {
  ei::RigidLayerSettings settings;
  settings.mode = ei::Coupling::direct;
  ei::RigidLayer layer(laryngoscope_capsules(), settings, pose_at(Eigen::Vector3d(0, 0.02, 0)));
  layer.add_static_mesh(bone_block(), ei::MeshRole::blocking, "bones");
  const PressResult result = press_into_bone(layer, 0.003);
  EXPECT_NEAR(result.final_proxy_depth_m, 0.003, 1e-6);
  EXPECT_NEAR(layer.max_blocking_penetration_m(), 0.003, 1e-5);
  // Penetrating all along the hold: the last non-colliding pose is the last one within the allowed depth.
  const double last_depth = depth_below_plane(laryngoscope_capsules(), layer.last_non_colliding_proxy_pose());
  EXPECT_LE(last_depth, settings.allowed_penetration_m + 1e-6);
  EXPECT_GT(last_depth, 0.0);  // frames are 0.29 mm apart near the surface, so the last one is close below
}

TEST(RigidLayer, RefitMovesTheCollisionSurface) {
  ei::RigidLayer layer(laryngoscope_capsules(), {}, pose_at(Eigen::Vector3d(0, 0.05, 0)));
  eti::geometry::MeshData box = bone_block();
  const std::int32_t id = layer.add_static_mesh(box, ei::MeshRole::blocking, "bones");
  const Eigen::Vector3d origin(0.011, 0.03, 0.007), down(0, -1, 0);
  auto hit = layer.ray_cast(origin, down, 1.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->point_m.y(), 0.0, 1e-6);
  EXPECT_NEAR(hit->distance_m, 0.03, 1e-6);
  // Head raised 12 mm: vertices skinned upwards, BVH refitted (the new bounds exceed the old ones).
  for (Eigen::Vector3d& v : box.vertices) v.y() += 0.012;
  layer.update_static_mesh_vertices(id, box.vertices);
  hit = layer.ray_cast(origin, down, 1.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->point_m.y(), 0.012, 1e-6);
  EXPECT_GT(hit->normal.y(), 0.999);
  // Rigid placement on top of the vertices.
  layer.set_static_mesh_pose(id, pose_at(Eigen::Vector3d(0, -0.002, 0)));
  hit = layer.ray_cast(origin, down, 1.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->point_m.y(), 0.010, 1e-6);
  EXPECT_FALSE(layer.ray_cast(origin, Eigen::Vector3d(0, 1, 0), 1.0).has_value());
  EXPECT_THROW(layer.update_static_mesh_vertices(id, std::span(box.vertices).first(3)), eti::Error);
}

TEST(RigidLayer, RayCastNamesTheTriangleAndItsLabel) {
  ei::RigidLayer layer(laryngoscope_capsules(), {}, pose_at(Eigen::Vector3d(0, 0.5, 0)));
  eti::geometry::MeshData box = bone_block();
  box.triangle_labels.assign(box.triangles.size(), 1);
  // Label the top-face triangles over x > 0 as 7.
  for (std::size_t t = 0; t < box.triangles.size(); ++t) {
    const Eigen::Vector3d centroid =
        (box.vertices[box.triangles[t][0]] + box.vertices[box.triangles[t][1]] + box.vertices[box.triangles[t][2]]) / 3;
    if (centroid.y() > -1e-9 && centroid.x() > 0) box.triangle_labels[t] = 7;
  }
  const std::int32_t bones = layer.add_static_mesh(bone_block(), ei::MeshRole::blocking, "bones");
  eti::geometry::transform_mesh(box, pose_at(Eigen::Vector3d(0, 0.2, 0)));
  const std::int32_t anatomy = layer.add_static_mesh(box, ei::MeshRole::sensing, "anatomy");
  auto hit = layer.ray_cast(Eigen::Vector3d(0.02, 0.3, 0.01), Eigen::Vector3d(0, -1, 0), 1.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->mesh, anatomy);
  EXPECT_EQ(hit->label, 7);
  EXPECT_EQ(box.triangle_labels[static_cast<std::size_t>(hit->triangle)], 7);
  hit = layer.ray_cast(Eigen::Vector3d(-0.02, 0.3, 0.01), Eigen::Vector3d(0, -1, 0), 1.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->label, 1);
  hit = layer.ray_cast(Eigen::Vector3d(-0.02, 0.3, 0.01), Eigen::Vector3d(0, -1, 0), 1.0, bones);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->mesh, bones);
  EXPECT_NEAR(hit->point_m.y(), 0.0, 1e-6);
  EXPECT_EQ(layer.static_mesh_name(anatomy), "anatomy");
}

TEST(RigidLayer, SteppingIsDeterministic) {
  auto run = [] {
    ei::RigidLayer layer(laryngoscope_capsules(), {}, pose_at(Eigen::Vector3d(0, 0.02, 0)));
    layer.add_static_mesh(bone_block(), ei::MeshRole::blocking, "bones");
    std::vector<double> trace;
    for (int frame = 1; frame <= 30; ++frame) {
      Pose target = pose_at(Eigen::Vector3d(0.001 * frame, 0.02 - 0.001 * frame, 0));
      target.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * frame, Eigen::Vector3d(0, 0, 1)));
      layer.set_kinematic_target(target);
      layer.step(frame_s);
      const Pose proxy = layer.proxy_pose();
      for (int k = 0; k < 3; ++k) trace.push_back(proxy.position[k]);
      for (int k = 0; k < 4; ++k) trace.push_back(proxy.orientation.coeffs()[k]);
    }
    return trace;
  };
  const auto first = run(), second = run();
  ASSERT_EQ(first.size(), second.size());
  EXPECT_EQ(std::memcmp(first.data(), second.data(), first.size() * sizeof(double)), 0);
}

TEST(RigidLayer, FollowsAFreeTargetAndRejectsBadInput) {
  ei::RigidLayer layer(laryngoscope_capsules(), {}, Pose::identity());
  Pose target = pose_at(Eigen::Vector3d(0.01, 0.02, -0.01));
  target.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()));
  for (int i = 0; i < 60; ++i) {
    layer.set_kinematic_target(target);
    layer.step(frame_s);
  }
  EXPECT_LT((layer.proxy_pose().position - target.position).norm(), 1e-5);
  EXPECT_LT(layer.proxy_pose().orientation.angularDistance(target.orientation), 1e-4);
  EXPECT_TRUE(layer.contacts().empty());
  EXPECT_THROW(ei::RigidLayer({}, {}, Pose::identity()), eti::Error);
  EXPECT_THROW(ei::RigidLayer({{Pose::identity(), -1.0, 0.01}}, {}, Pose::identity()), eti::Error);
  EXPECT_THROW(layer.set_kinematic_target(pose_at(Eigen::Vector3d(NAN, 0, 0))), eti::Error);
  EXPECT_THROW(layer.step(0.0), eti::Error);
}

// The per-pair lists of nearby triangles change nothing: a blade pressed into the bone and slid along it (several
// cm, so the lists are rebuilt), with the bone raised by a vertex update and moved rigidly on the way, gives the
// same proxy poses and contacts bit for bit as a BVH query in every substep.
TEST(RigidLayer, TriangleListsGiveTheContactsOfAFullQueryBitForBit) {
  auto run = [](double slack_m) {
    ei::RigidLayerSettings settings;
    settings.triangle_cache_slack_m = slack_m;
    ei::RigidLayer layer(laryngoscope_capsules(), settings, pose_at(Eigen::Vector3d(0, 0.02, 0)));
    eti::geometry::MeshData bone = bone_block();
    const std::int32_t id = layer.add_static_mesh(bone, ei::MeshRole::blocking, "bones");
    std::vector<double> trace;
    for (int frame = 1; frame <= 90; ++frame) {
      if (frame == 40) {
        for (Eigen::Vector3d& v : bone.vertices) v.y() += 0.002;
        layer.update_static_mesh_vertices(id, bone.vertices);
      }
      if (frame == 60) layer.set_static_mesh_pose(id, pose_at(Eigen::Vector3d(0.001, -0.001, 0)));
      Pose target =
          pose_at(Eigen::Vector3d(-0.02 + 0.0005 * frame, std::max(0.001, 0.02 - 0.001 * frame), 0.0002 * frame));
      target.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.004 * frame, Eigen::Vector3d(0, 1, 1).normalized()));
      layer.set_kinematic_target(target);
      layer.step(frame_s);
      const Pose proxy = layer.proxy_pose();
      for (int k = 0; k < 3; ++k) trace.push_back(proxy.position[k]);
      for (int k = 0; k < 4; ++k) trace.push_back(proxy.orientation.coeffs()[k]);
      for (const ei::RigidContact& contact : layer.contacts()) {
        trace.push_back(contact.distance_m);
        trace.push_back(contact.triangle);
        for (int k = 0; k < 3; ++k) trace.push_back(contact.normal[k]);
      }
    }
    return std::make_pair(trace, layer.max_blocking_penetration_m());
  };
  const auto [listed, listed_depth] = run(3e-3);
  const auto [queried, queried_depth] = run(0.0);
  ASSERT_EQ(listed.size(), queried.size());
  EXPECT_GT(listed.size(), 90u * 7u + 100u);  // contacts were made
  EXPECT_EQ(std::memcmp(listed.data(), queried.data(), listed.size() * sizeof(double)), 0);
  EXPECT_EQ(listed_depth, queried_depth);
  ei::RigidLayerSettings bad;
  bad.triangle_cache_slack_m = -1e-3;
  EXPECT_THROW(ei::RigidLayer(laryngoscope_capsules(), bad, Pose::identity()), eti::Error);
}

namespace {
// A gum-like ridge along x: a sphere of 2.2 mm swept along a bent polyline (the procedural upper gums' radius).
const std::vector<Eigen::Vector3d>& ridge_polyline() {
  static const std::vector<Eigen::Vector3d> points{{-0.02, 0, 0}, {-0.005, 0, 0.002}, {0.01, 0, 0.001}, {0.02, 0, 0}};
  return points;
}
constexpr double ridge_radius_m = 0.0022;

double distance_to_polyline(const Eigen::Vector3d& point, const std::vector<Eigen::Vector3d>& polyline) {
  double best = 1e9;
  for (std::size_t k = 0; k + 1 < polyline.size(); ++k) {
    const Eigen::Vector3d a = polyline[k], ab = polyline[k + 1] - a;
    const double t = std::clamp((point - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (point - (a + t * ab)).norm());
  }
  return best;
}

// One thin blade capsule (1 mm radius, 10 mm core) along z, centred at `centre`.
std::vector<ei::InstrumentCapsule> thin_blade() {
  ei::InstrumentCapsule blade{Pose::identity(), 0.001, 0.005};
  blade.local_pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()));
  return {blade};
}
}  // namespace

TEST(RigidLayer, ACapsuleChainReportsItsExactSurface) {
  ei::RigidLayerSettings settings;
  settings.mode = ei::Coupling::direct;
  // The blade's core 2.9 mm above the ridge's axis at x = 0.01 (0.3 mm of blade inside the 2.2 mm ridge), then
  // 3.15 mm (0.05 mm inside).
  for (const double height_m : {0.0029, 0.00315}) {
    const Pose pose = pose_at(Eigen::Vector3d(0.01, height_m, 0.001));
    ei::RigidLayer layer(thin_blade(), settings, pose);
    const std::int32_t id =
        layer.add_static_capsules(ridge_polyline(), ridge_radius_m, ei::MeshRole::blocking, "ridge", 7);
    layer.set_kinematic_target(pose);
    layer.step(frame_s);
    ASSERT_FALSE(layer.contacts().empty()) << height_m;
    const double exact_m = height_m - ridge_radius_m - 0.001;  // the core crosses the segments' joint at x = 0.01
    double closest_m = 1e9;
    for (const ei::RigidContact& contact : layer.contacts()) {
      EXPECT_EQ(contact.mesh, id);
      EXPECT_EQ(contact.label, 7);
      EXPECT_GE(contact.triangle, 0);  // the segment
      EXPECT_LT(contact.triangle, 3);
      EXPECT_GT(contact.normal.y(), 0.99);
      closest_m = std::min(closest_m, contact.distance_m);
    }
    EXPECT_NEAR(closest_m, exact_m, 2e-6) << height_m;  // float
    EXPECT_NEAR(layer.max_blocking_penetration_m(), std::max(0.0, -exact_m), 2e-6);
  }
  // Ray casts see the chain: straight down onto the ridge at x = -0.005 (its joint at z = 0.002).
  ei::RigidLayer layer(thin_blade(), settings, pose_at(Eigen::Vector3d(0, 0.05, 0)));
  const std::int32_t id = layer.add_static_capsules(ridge_polyline(), ridge_radius_m, ei::MeshRole::sensing, "r", 3);
  const auto hit = layer.ray_cast(Eigen::Vector3d(-0.005, 0.01, 0.002), Eigen::Vector3d(0, -1, 0), 0.05);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->mesh, id);
  EXPECT_EQ(hit->label, 3);
  EXPECT_NEAR(hit->distance_m, 0.01 - ridge_radius_m, 2e-6);
  // Placed rigidly like a mesh, and only so.
  layer.set_static_mesh_pose(id, pose_at(Eigen::Vector3d(0, 0.001, 0)));
  EXPECT_NEAR(layer.ray_cast(Eigen::Vector3d(-0.005, 0.01, 0.002), Eigen::Vector3d(0, -1, 0), 0.05)->distance_m,
              0.009 - ridge_radius_m, 2e-6);
  std::vector<Eigen::Vector3d> vertices(4, Eigen::Vector3d::Zero());
  EXPECT_THROW(layer.update_static_mesh_vertices(id, vertices), eti::Error);
  EXPECT_THROW(layer.add_static_capsules({{0, 0, 0}}, 0.001, ei::MeshRole::blocking, "one point", 0), eti::Error);
  EXPECT_THROW(layer.add_static_capsules(ridge_polyline(), 0.0, ei::MeshRole::blocking, "flat", 0), eti::Error);
}

// A triangle mesh is a surface: a blade whose core has gone deeper than its radius meets the walls from inside, which
// hold it in (the hand lifts it to 2.5 mm above the axis; it stays at 0.4 mm). The capsule chain's distance is
// signed, so it pushes the blade out to rest on the ridge. (With the upper gums as a mesh, the term scene's blade goes
// inside them and no gum force is measured; the rigid layer therefore collides with their capsule chain.)
TEST(RigidLayer, ABladeInsideARidgeIsPushedOutByItsCapsulesNotByItsMesh) {
  const Pose inside = pose_at(Eigen::Vector3d(0.01, 0.0005, 0.001));  // core 0.5 mm above the axis: 1.7 mm deep
  auto settle = [&](bool capsules) {
    ei::RigidLayer layer(thin_blade(), {}, inside);
    if (capsules) {
      layer.add_static_capsules(ridge_polyline(), ridge_radius_m, ei::MeshRole::blocking, "ridge", 1);
    } else {
      layer.add_static_mesh(eti::geometry::make_tube_mesh(ridge_polyline(), ridge_radius_m, 48), ei::MeshRole::blocking,
                            "ridge");
    }
    for (int frame = 0; frame < 30; ++frame) {
      layer.set_kinematic_target(pose_at(Eigen::Vector3d(0.01, 0.0005 + 0.0002 * frame, 0.001)));  // lifting
      layer.step(frame_s);
    }
    // The blade held 2.5 mm above the axis (0.7 mm into the ridge): where is the proxy's core?
    for (int frame = 0; frame < 30; ++frame) {
      layer.set_kinematic_target(pose_at(Eigen::Vector3d(0.01, 0.0025, 0.001)));
      layer.step(frame_s);
    }
    return distance_to_polyline(layer.proxy_pose().position, ridge_polyline());
  };
  const double with_capsules_m = settle(true);
  const double with_mesh_m = settle(false);
  std::cout << "blade core from the ridge axis: capsules " << with_capsules_m * 1e3 << " mm, mesh " << with_mesh_m * 1e3
            << " mm (surface contact at " << (ridge_radius_m + 0.001) * 1e3 << " mm)\n";
  EXPECT_NEAR(with_capsules_m, ridge_radius_m + 0.001, 1e-3);  // resting on the ridge (allowed penetration 1 mm)
  EXPECT_GT(with_capsules_m, ridge_radius_m + 0.0005);
  EXPECT_LT(with_mesh_m, ridge_radius_m);  // still inside
}
