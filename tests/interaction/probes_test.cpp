#include "eti/interaction/probes.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <vector>

#include "eti/common/error.hpp"
#include "instrument_fixture.hpp"

namespace ei = eti::interaction;
using ei::Pose;
using ei::testing::pose_at;

namespace {
// Blade tip of the fixture's laryngoscope: the distal capsule's far end.
const Eigen::Vector3d blade_tip_local(0.04, 0.001, 0.0);
// The built-in scenes' gum stiffness.
const ei::GumStiffness gum_1000{1000.0};
}  // namespace

TEST(Probes, GumForceRisesMonotonicallyWithPenetration) {
  ei::RigidLayer layer(ei::testing::laryngoscope_capsules(), {}, pose_at(Eigen::Vector3d(0, 0.01, 0)));
  const std::int32_t gums = layer.add_static_mesh(ei::testing::bone_block(), ei::MeshRole::blocking, "upper_gums");
  std::vector<double> forces;
  double previous_height = 0.01;
  for (double depth_mm : {0.0, 1.0, 2.0, 3.0, 4.0, 6.0}) {
    const double height = 0.004 - 0.001 * depth_mm;  // blade bottom depth_mm below the gum surface
    for (int frame = 1; frame <= 12; ++frame) {
      const double alpha = std::min(1.0, frame / 6.0);
      layer.set_kinematic_target(pose_at(Eigen::Vector3d(0, previous_height + alpha * (height - previous_height), 0)));
      layer.step(1.0 / 60.0);
    }
    previous_height = height;
    const ei::GumProbe probe =
        ei::gum_probe(layer.contacts(), gums, layer.kinematic_pose(), layer.proxy_pose(), blade_tip_local, gum_1000);
    if (depth_mm > 0.0) {
      EXPECT_GT(probe.contacts, 0);
      EXPECT_NEAR(probe.penetration_m, 0.001 * depth_mm, 1e-4) << depth_mm << " mm";
      EXPECT_NEAR(probe.force_N, 1000.0 * probe.penetration_m, 1e-12);
      // The gums push the blade back out of their top face (+y), as hard as the probe says.
      EXPECT_NEAR(probe.force_on_blade_N.y(), probe.force_N, 1e-3 * probe.force_N);
      EXPECT_NEAR(probe.force_on_blade_N.norm(), probe.force_N, 1e-12 * probe.force_N);
    } else {
      EXPECT_LT(probe.penetration_m, 1e-4);
    }
    EXPECT_EQ(probe.colour, std::clamp(probe.force_N / 8.0, 0.0, 1.0));
    if (!forces.empty()) {
      EXPECT_GT(probe.force_N, forces.back()) << depth_mm << " mm";
    }
    forces.push_back(probe.force_N);
  }
  // No gum contacts: nothing.
  EXPECT_EQ(
      ei::gum_probe(layer.contacts(), gums + 1, layer.kinematic_pose(), layer.proxy_pose(), blade_tip_local, gum_1000)
          .force_N,
      0.0);
  EXPECT_EQ(ei::gum_colour(100.0, gum_1000), 1.0);
  EXPECT_EQ(ei::gum_colour_rgb(0.0), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(ei::gum_colour_rgb(1.0), Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(ei::gum_colour_rgb(0.5), Eigen::Vector3d(1, 1, 0));
}

TEST(Probes, GumPenetrationByHandConstructedContact) {
  // Proxy held on the gum surface (y = 0, normal +y) while the kinematic blade is 3 mm lower.
  ei::RigidContact contact;
  contact.mesh = 2;
  contact.point_on_mesh_m = Eigen::Vector3d(0.01, 0.0, 0.0);
  contact.point_on_proxy_m = Eigen::Vector3d(0.01, 0.0, 0.0);
  contact.normal = Eigen::Vector3d::UnitY();
  const Pose proxy = pose_at(Eigen::Vector3d(0, 0.004, 0));
  const Pose kinematic = pose_at(Eigen::Vector3d(0, 0.001, 0));
  const std::vector<ei::RigidContact> contacts{contact};
  const ei::GumProbe probe = ei::gum_probe(contacts, 2, kinematic, proxy, blade_tip_local, ei::GumStiffness{2500.0});
  EXPECT_NEAR(probe.penetration_m, 0.003, 1e-15);
  // The stiffness it is given, and nothing else, scales the force: 2500 N/m x 3 mm along the contact normal.
  EXPECT_NEAR(probe.force_N, 7.5, 1e-12);
  EXPECT_NEAR(probe.force_on_blade_N.y(), 7.5, 1e-12);
  EXPECT_EQ(probe.force_on_blade_N.x(), 0.0);
  // Kinematic above the proxy (held back elsewhere): aligning the tips leaves no penetration.
  const ei::GumProbe above =
      ei::gum_probe(contacts, 2, pose_at(Eigen::Vector3d(0, 0.01, 0)), proxy, blade_tip_local, gum_1000);
  EXPECT_EQ(above.penetration_m, 0.0);
  EXPECT_EQ(above.force_on_blade_N, Eigen::Vector3d::Zero());
}

namespace {
enum TestLabel : std::int32_t { glottis = 0, uvula, epiglottis, esophagus, palate };
ei::Structure structure_of(std::int32_t label) {
  switch (label) {
    case glottis:
      return ei::Structure::glottis;
    case uvula:
      return ei::Structure::uvula;
    case epiglottis:
      return ei::Structure::epiglottis;
    case esophagus:
      return ei::Structure::esophagus;
    default:
      return ei::Structure::other;
  }
}
eti::geometry::MeshData labelled_box(const Eigen::Vector3d& centre, std::int32_t label) {
  auto box = eti::geometry::make_box_mesh(Eigen::Vector3d(0.005, 0.005, 0.005), 1);
  eti::geometry::transform_mesh(box, pose_at(centre));
  box.triangle_labels.assign(box.triangles.size(), label);
  return box;
}
Pose aimed_at(const Eigen::Vector3d& from, const Eigen::Vector3d& target) {
  Pose light = pose_at(from);
  light.orientation = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), (target - from).normalized());
  return light;
}
}  // namespace

TEST(Probes, SightLineNamesTheStructureItHits) {
  ei::RigidLayer layer(ei::testing::laryngoscope_capsules(), {}, pose_at(Eigen::Vector3d(0, 0.5, 0)));
  const Eigen::Vector3d glottis_at(0.06, 0, 0), uvula_at(0.03, 0.03, 0), epiglottis_at(0.04, -0.02, 0.0),
      esophagus_at(0.06, 0, -0.03), palate_at(0.0, 0.04, 0);
  layer.add_static_mesh(labelled_box(glottis_at, glottis), ei::MeshRole::sensing, "glottis");
  layer.add_static_mesh(labelled_box(uvula_at, uvula), ei::MeshRole::sensing, "uvula");
  layer.add_static_mesh(labelled_box(epiglottis_at, epiglottis), ei::MeshRole::sensing, "epiglottis");
  layer.add_static_mesh(labelled_box(esophagus_at, esophagus), ei::MeshRole::sensing, "esophagus");
  layer.add_static_mesh(labelled_box(palate_at, palate), ei::MeshRole::sensing, "palate");
  const Eigen::Vector3d light(0, 0, 0);
  struct Case {
    Eigen::Vector3d target;
    ei::Structure expected;
    double face_distance_m;
  };
  const Case cases[] = {{glottis_at, ei::Structure::glottis, 0.055},
                        {uvula_at, ei::Structure::uvula, -1},
                        {epiglottis_at, ei::Structure::epiglottis, -1},
                        {esophagus_at, ei::Structure::esophagus, -1},
                        {palate_at, ei::Structure::other, 0.035}};
  for (const Case& c : cases) {
    const ei::SightLine line = ei::sight_line(layer, aimed_at(light, c.target));
    ASSERT_TRUE(line.hit);
    EXPECT_STREQ(ei::structure_name(structure_of(line.label)), ei::structure_name(c.expected));
    if (c.face_distance_m > 0) {
      EXPECT_NEAR(line.distance_m, c.face_distance_m, 1e-6);
    }
  }
  // Looking away: no hit, NaN point.
  const ei::SightLine miss = ei::sight_line(layer, aimed_at(light, Eigen::Vector3d(-1, 0, 0)));
  EXPECT_FALSE(miss.hit);
  EXPECT_EQ(miss.label, -1);
  EXPECT_TRUE(std::isnan(miss.point_m.x()));
}

TEST(Probes, GlotticOpeningIs100At50AtAnd0AtTopMidpointAndBottomPivots) {
  const ei::GlottisPivots pivots{Eigen::Vector3d(0.002, 0.0, 0.004), Eigen::Vector3d(-0.002, 0.003, 0.0),
                                 Eigen::Vector3d(-0.002, 0.0, -0.004)};
  const Eigen::Vector3d eye(0.03, 0.02, 0.05);
  auto opening = [&](const Eigen::Vector3d& target) {
    return ei::glottic_opening_fraction(pivots, eye, (target - eye).normalized());
  };
  EXPECT_NEAR(opening(pivots.top_m), 1.0, 1e-12);
  EXPECT_NEAR(opening(0.5 * (pivots.top_m + pivots.bottom_m)), 0.5, 1e-12);
  EXPECT_NEAR(opening(pivots.bottom_m), 0.0, 1e-12);
  EXPECT_NEAR(opening(pivots.bottom_m + 0.25 * (pivots.top_m - pivots.bottom_m)), 0.25, 1e-12);
  // The side pivot lies in the plane off the axis: only its projection counts,
  // (side - bottom).(top - bottom) / |top - bottom|^2 = (0.004 * 0.008) / (0.004^2 + 0.008^2) = 0.4.
  EXPECT_NEAR(opening(pivots.side_m), 0.4, 1e-12);
  EXPECT_EQ(opening(pivots.top_m + (pivots.top_m - pivots.bottom_m)), 1.0);     // past the top: clamped
  EXPECT_EQ(opening(pivots.bottom_m - (pivots.top_m - pivots.bottom_m)), 0.0);  // short of the bottom
  EXPECT_EQ(ei::glottic_opening_fraction(pivots, eye, -(pivots.top_m - eye).normalized()), 0.0);  // behind
  const ei::GlottisPivots collinear{Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d(0, 0, 0)};
  EXPECT_THROW(ei::glottic_opening_fraction(collinear, eye, Eigen::Vector3d::UnitX()), eti::Error);
}

// Depth along the airway: an L-shaped path (4 cm into the mouth, then 3 cm down the pharynx); a point beside either
// leg is as deep as its foot on it, a point past the bend's corner as deep as the corner, a point beyond the end as
// deep as the whole path; a path of one point is refused.
TEST(Probes, AirwayDepthIsTheArcLengthToTheNearestPathPoint) {
  const std::vector<Eigen::Vector3d> path = {Eigen::Vector3d(0.1, 0, 0.02), Eigen::Vector3d(0.06, 0, 0.02),
                                             Eigen::Vector3d(0.06, 0, -0.01)};
  EXPECT_NEAR(ei::airway_depth_m(Eigen::Vector3d(0.08, 0.003, 0.022), path), 0.02, 1e-15);
  EXPECT_NEAR(ei::airway_depth_m(Eigen::Vector3d(0.058, 0.001, 0.0), path), 0.04 + 0.02, 1e-15);
  EXPECT_NEAR(ei::airway_depth_m(Eigen::Vector3d(0.05, 0, 0.03), path), 0.04, 1e-15);
  EXPECT_NEAR(ei::airway_depth_m(Eigen::Vector3d(0.06, 0, -0.03), path), 0.07, 1e-15);
  EXPECT_EQ(ei::airway_depth_m(Eigen::Vector3d(0.12, 0, 0.02), path), 0.0);
  EXPECT_THROW(ei::airway_depth_m(Eigen::Vector3d::Zero(), std::span(path).first(1)), eti::Error);
}

TEST(Probes, InsertionDepthAndBladeAnglesInTheHeadFrame) {
  const Eigen::Vector3d mouth(0.1, 0.0, 0.02), into(-1, 0, 0);
  EXPECT_NEAR(ei::insertion_depth_m(Eigen::Vector3d(0.07, 0.01, 0.02), mouth, into), 0.03, 1e-15);
  EXPECT_EQ(ei::insertion_depth_m(Eigen::Vector3d(0.12, 0.0, 0.02), mouth, into), 0.0);

  Pose head = pose_at(Eigen::Vector3d(0.01, 0.02, 0.03));
  head.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.35, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()));
  const double yaw = 0.3, pitch = -0.4, roll = 0.2;
  Pose blade = head;
  blade.orientation = head.orientation * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                      Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  const ei::BladeAngles angles = ei::blade_angles_in_head(head, blade);
  EXPECT_NEAR(angles.yaw_rad, yaw, 1e-12);
  EXPECT_NEAR(angles.pitch_rad, pitch, 1e-12);
  EXPECT_NEAR(angles.roll_rad, roll, 1e-12);
}

// A blade inserted straight into the mouth points along the head frame's -x: seen from the operator's side of the
// head its yaw is 0 and tremor either way stays small, instead of wrapping between +pi and -pi.
TEST(Probes, StraightBladeHasZeroYawInTheOperatorsView) {
  Pose head = pose_at(Eigen::Vector3d(0.01, 0.02, 0.03));
  head.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()));
  for (const double tremor : {-0.01, 0.0, 0.01}) {
    Pose blade = head;
    blade.orientation = head.orientation * Eigen::AngleAxisd(std::numbers::pi + tremor, Eigen::Vector3d::UnitZ()) *
                        Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY());
    const ei::BladeAngles raw = ei::blade_angles_in_head(head, blade);
    EXPECT_GT(std::abs(raw.yaw_rad), 3.0) << "in the anatomy's head frame the yaw sits near +-pi";
    const ei::BladeAngles seen = ei::blade_angles_in_head(ei::operator_view_of_head(head), blade);
    EXPECT_NEAR(seen.yaw_rad, tremor, 1e-12);
    EXPECT_NEAR(seen.pitch_rad, 0.5, 1e-12) << "pitch is unchanged";
  }
}

TEST(Probes, EttPlacementInTracheaVersusEsophagus) {
  ei::EttRegions regions;
  regions.airway.pose = pose_at(Eigen::Vector3d(-0.02, 0, 0.0));
  regions.airway.pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  regions.airway.half_extents_m = Eigen::Vector3d(0.015, 0.003, 0.003);
  regions.esophagus.pose = pose_at(Eigen::Vector3d(-0.02, 0, -0.01));
  regions.esophagus.half_extents_m = Eigen::Vector3d(0.015, 0.004, 0.003);
  // A tip ring of four particles around a centre.
  auto ring = [](const Eigen::Vector3d& centre) {
    return std::vector<Eigen::Vector3d>{centre + Eigen::Vector3d(0, 0.001, 0), centre - Eigen::Vector3d(0, 0.001, 0),
                                        centre + Eigen::Vector3d(0, 0, 0.001), centre - Eigen::Vector3d(0, 0, 0.001)};
  };
  const std::vector<std::int32_t> tip = {0, 1, 2, 3};
  EXPECT_EQ(ei::ett_placement(regions, ring(regions.airway.pose.position), tip), ei::EttPlacement::airway);
  EXPECT_EQ(ei::ett_placement(regions, ring(regions.esophagus.pose.position), tip), ei::EttPlacement::esophagus);
  EXPECT_EQ(ei::ett_placement(regions, ring(Eigen::Vector3d(0.05, 0, 0)), tip), ei::EttPlacement::neither);
  // The airway box is rotated: a point inside the axis-aligned extent but outside the rotated box is not in it.
  EXPECT_FALSE(regions.airway.contains(regions.airway.pose.position + Eigen::Vector3d(0.014, 0, 0)));
  EXPECT_TRUE(regions.airway.contains(regions.airway.pose.apply(Eigen::Vector3d(0.014, 0, 0))));
  const auto positions = ring(regions.airway.pose.position);
  EXPECT_EQ(ei::particles_inside(regions.airway, positions, 0, 4), 4);
  EXPECT_EQ(ei::particles_inside(regions.esophagus, positions, 0, 4), 0);
  EXPECT_THROW(ei::particles_inside(regions.airway, positions, 2, 4), eti::Error);

  const std::vector<Eigen::Vector3d> velocities = {{0.1, 0, 0}, {0.3, 0, 0}, {0.2, 0.4, 0}, {0.2, -0.4, 0}};
  const ei::EttTip t = ei::ett_tip(positions, velocities, tip);
  EXPECT_LT((t.position_m - regions.airway.pose.position).norm(), 1e-15);
  EXPECT_LT((t.velocity_m_per_s - Eigen::Vector3d(0.2, 0, 0)).norm(), 1e-15);
  EXPECT_THROW(ei::ett_tip(positions, velocities, std::vector<std::int32_t>{7}), eti::Error);
}

TEST(Probes, BladeOnEpiglottisHeadAngleAndAxisAlignment) {
  std::vector<eti::sim::Contact> contacts(2);
  contacts[0].particle = 5;
  contacts[0].shape = 1;
  contacts[1].particle = 40;
  contacts[1].shape = 2;
  const std::vector<std::int32_t> distal_blade = {2};
  EXPECT_TRUE(ei::shapes_touch_particles(contacts, distal_blade, 30, 20));  // particle 40 in [30, 50)
  EXPECT_FALSE(ei::shapes_touch_particles(contacts, distal_blade, 0, 20));  // particle 5 touches shape 1 only
  EXPECT_FALSE(ei::shapes_touch_particles(contacts, distal_blade, 41, 20));

  Pose initial = pose_at(Eigen::Vector3d::Zero());
  initial.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()));
  Pose raised = initial;
  raised.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitY())) * initial.orientation;
  EXPECT_NEAR(ei::head_angle_rad(initial, raised, Eigen::Vector3d::UnitY()), 0.25, 1e-12);
  EXPECT_NEAR(ei::head_angle_rad(raised, initial, Eigen::Vector3d::UnitY()), -0.25, 1e-12);

  EXPECT_NEAR(ei::axis_angle_rad(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0)), M_PI / 4, 1e-12);
  EXPECT_NEAR(ei::axis_angle_rad(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 1, 0)), M_PI / 4, 1e-12);
  EXPECT_NEAR(ei::axis_angle_rad(Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(0, 0, -1)), 0.0, 1e-12);
}
