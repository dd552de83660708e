// The procedural anatomy: closed labelled meshes, plausible dimensions, landmarks and outcome boxes.
#include "eti/airway/anatomy.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_check.hpp"

namespace eti::airway {
namespace {
const Anatomy& term_anatomy() {
  static const Anatomy anatomy = build_anatomy(anatomy_parameters(PatientPreset::term));
  return anatomy;
}

TEST(AirwayAnatomy, EveryPartIsAClosedLabelledMesh) {
  for (const PatientPreset preset : {PatientPreset::term, PatientPreset::preterm}) {
    const Anatomy anatomy = preset == PatientPreset::term ? term_anatomy() : build_anatomy(anatomy_parameters(preset));
    ASSERT_EQ(anatomy.parts.size(), static_cast<std::size_t>(kPartCount));
    for (int i = 0; i < kPartCount; ++i) {
      const AnatomyPart& part = anatomy.parts[static_cast<std::size_t>(i)];
      SCOPED_TRACE(std::string(part_label(part.part)));
      EXPECT_EQ(static_cast<int>(part.part), i);
      const geometry::MeshCheck check = geometry::check_mesh(part.mesh);
      EXPECT_EQ(check.boundary_edges, 0u);
      EXPECT_EQ(check.non_manifold_edges, 0u);
      EXPECT_EQ(check.misoriented_edges, 0u);
      EXPECT_EQ(check.degenerate_triangles, 0u);
      EXPECT_GT(check.volume_m3, 0.0);
      EXPECT_TRUE(check.watertight());
      ASSERT_EQ(part.mesh.triangle_labels.size(), part.mesh.triangles.size());
      for (const auto label : part.mesh.triangle_labels) ASSERT_EQ(label, i);
      EXPECT_EQ(part_from_label(part_label(part.part)), part.part);
    }
  }
}
}  // namespace
}  // namespace eti::airway

namespace eti::airway {
namespace {
TEST(AirwayAnatomy, GlottisPointsSpanAPlaneAcrossTheAirway) {
  const Landmarks& m = term_anatomy().landmarks;
  const Eigen::Vector3d normal =
      (m.glottis_points_m[1] - m.glottis_points_m[0]).cross(m.glottis_points_m[2] - m.glottis_points_m[0]);
  // Triangle area: half the cross product; a 5 mm x 3 mm glottis gives 7.5 mm^2.
  EXPECT_NEAR(0.5 * normal.norm(), 0.5 * 0.005 * 0.003, 1e-9);
  // The plane is crossed by the laryngeal axis (it is the opening the tube goes through), not parallel to it.
  EXPECT_GT(std::abs(normal.normalized().dot(m.laryngeal_axis.direction)), 0.9);
  // The glottis centre is in the open airway.
  EXPECT_LT(term_anatomy().lumen_signed_distance(m.glottis_center_m), 0.0);
}

TEST(AirwayAnatomy, AirwayAndEsophagusBoxesAreDisjointAndInTheirLumens) {
  for (const PatientPreset preset : {PatientPreset::term, PatientPreset::preterm}) {
    const Anatomy anatomy = build_anatomy(anatomy_parameters(preset), 0.004);
    const Landmarks& m = anatomy.landmarks;
    // Separating-axis test on the two oriented boxes: both are aligned with their tubes, which run along -x, so the
    // world z gap between them is the separation.
    const auto corners = [](const OrientedBox& box) {
      std::vector<Eigen::Vector3d> points;
      for (int c = 0; c < 8; ++c)
        points.push_back(box.pose.apply(
            Eigen::Vector3d((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1).cwiseProduct(box.half_extents_m)));
      return points;
    };
    double airway_min_z = 1e9, esophagus_max_z = -1e9;
    for (const auto& p : corners(m.airway_box)) airway_min_z = std::min(airway_min_z, p.z());
    for (const auto& p : corners(m.esophagus_box)) esophagus_max_z = std::max(esophagus_max_z, p.z());
    EXPECT_GT(airway_min_z - esophagus_max_z, 0.003) << "boxes at least 3 mm apart";
    EXPECT_TRUE(m.airway_box.contains(m.airway_box.pose.position));
    EXPECT_FALSE(m.esophagus_box.contains(m.airway_box.pose.position));
    EXPECT_FALSE(m.airway_box.contains(m.esophagus_box.pose.position));
    EXPECT_LT(anatomy.lumen_signed_distance(m.airway_box.pose.position), 0.0);
    EXPECT_LT(anatomy.lumen_signed_distance(m.esophagus_box.pose.position), 0.0);
    // The airway box is below the glottis (caudal: smaller x), the tube tip's target.
    EXPECT_LT(m.airway_box.pose.position.x(), m.glottis_center_m.x());
  }
}

TEST(AirwayAnatomy, TermDimensionsMatchThePublishedRanges) {
  const AnatomyParameters term = anatomy_parameters(PatientPreset::term);
  const AnatomyParameters preterm = anatomy_parameters(PatientPreset::preterm);
  // ANATOMY.md: lips to glottis about 7 cm at term (tip-to-lip 9.5 cm with the tip ~2 cm below the cords).
  EXPECT_GT(term.lips_to_glottis_m, 0.065);
  EXPECT_LT(term.lips_to_glottis_m, 0.080);
  EXPECT_NEAR(preterm.lips_to_glottis_m / term.lips_to_glottis_m, 0.8, 0.01);
  // The 3.0 mm tube (outer 4.3 mm) fits the term trachea; the 2.5 mm tube (outer 3.6 mm) the preterm one.
  EXPECT_GT(2.0 * term.trachea_inner_radius_m, 0.0043);
  EXPECT_GT(2.0 * preterm.trachea_inner_radius_m, 0.0036);
  EXPECT_THROW(anatomy_parameters(PatientPreset::term, 2.5), Error);
}

TEST(AirwayAnatomy, TongueScaleGrowsTheTongueVolumeByItsCube) {
  const Anatomy normal = build_anatomy(anatomy_parameters(PatientPreset::term, 1.0), 0.0015);
  const Anatomy large = build_anatomy(anatomy_parameters(PatientPreset::term, 1.25), 0.0015);
  const double v1 = geometry::check_mesh(normal.part(Part::tongue).mesh).volume_m3;
  const double v2 = geometry::check_mesh(large.part(Part::tongue).mesh).volume_m3;
  // Ellipsoid volume 4/3 pi abc; meshing error a few percent.
  const AnatomyParameters& s = normal.parameters;
  const double analytic = 4.0 / 3.0 * M_PI * 0.125 * s.tongue_length_m * s.tongue_width_m * s.tongue_thickness_m;
  EXPECT_NEAR(v1 / analytic, 1.0, 0.05);
  EXPECT_NEAR(v2 / v1, 1.25 * 1.25 * 1.25, 0.08);
}
}  // namespace
}  // namespace eti::airway
