// Patient meshes in place of procedural parts: a part's own mesh, written to a file in mm with a registration,
// rebuilds the same body; a larger tongue gets proportionally more particles and stays attached; broken meshes and
// parts that cannot be replaced fail with the file named.
#include "eti/airway/patient_mesh.hpp"

#include <gtest/gtest.h>

#include "airway_test_util.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_check.hpp"
#include "eti/geometry/mesh_io.hpp"

namespace eti::airway {
namespace {
using Eigen::Vector3d;
using testing::as_patient_file;
using testing::coarse_term_scene;
using testing::shipped_scene;

std::string build_error(const schema::PatientMesh& mesh) {
  schema::SceneDescription description = shipped_scene("term-coarse");
  description.patient_meshes = {mesh};
  try {
    build_airway_scene(description);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(PatientMesh, APartsOwnMeshFromAFileRebuildsTheSameBone) {
  const AirwayScene& procedural = coarse_term_scene();
  const geometry::MeshData& mandible = procedural.anatomy.part(Part::mandible).mesh;
  schema::SceneDescription description = shipped_scene("term-coarse");
  description.patient_meshes = {as_patient_file(mandible, Part::mandible, geometry::MeshFormat::ply, {-10, 5, 2})};
  const AirwayScene scene = build_airway_scene(description);

  const geometry::MeshData& replaced = scene.anatomy.part(Part::mandible).mesh;
  ASSERT_EQ(replaced.vertices.size(), mandible.vertices.size());
  double worst_m = 0.0;
  for (std::size_t v = 0; v < mandible.vertices.size(); ++v)
    worst_m = std::max(worst_m, (replaced.vertices[v] - mandible.vertices[v]).norm());
  EXPECT_LT(worst_m, 1e-8) << "mm -> m and the registration undo the file's offset (single precision in Assimp)";
  EXPECT_EQ(replaced.triangle_labels.front(), static_cast<std::int32_t>(Part::mandible));
  // The bone's particles are the lattice points inside its (now sampled) solid near the tissue: the same body.
  const double ratio = static_cast<double>(scene.bodies.mandible.count) / procedural.bodies.mandible.count;
  EXPECT_NEAR(ratio, 1.0, 0.03) << scene.bodies.mandible.count << " vs " << procedural.bodies.mandible.count;
  EXPECT_NEAR(static_cast<double>(scene.bodies.tissue.count) / procedural.bodies.tissue.count, 1.0, 0.01);
}

TEST(PatientMesh, ALargerPatientTongueHasProportionallyMoreParticlesAndStaysAttached) {
  const AirwayScene& procedural = coarse_term_scene();
  const geometry::MeshData& tongue = procedural.anatomy.part(Part::tongue).mesh;
  schema::SceneDescription description = shipped_scene("term-coarse");
  description.patient_meshes = {as_patient_file(tongue, Part::tongue, geometry::MeshFormat::stl, {0, 0, 0}, 1.15)};
  const AirwayScene scene = build_airway_scene(description);
  const double volume_ratio = 1.15 * 1.15 * 1.15;
  const double ratio = static_cast<double>(scene.bodies.tongue.count) / procedural.bodies.tongue.count;
  EXPECT_NEAR(ratio / volume_ratio, 1.0, 0.1) << scene.bodies.tongue.count << " vs " << procedural.bodies.tongue.count;
  EXPECT_GT(scene.bodies.tongue_attachments.size(), procedural.bodies.tongue_attachments.size())
      << "more floor for a larger tongue";

  // Under gravity for 2 s the patient tongue hangs on its mouth-floor springs as the procedural one does.
  sim::State state = sim::initial_state(scene.model);
  const std::vector<Vector3d> rest = state.positions_m;
  ASSERT_TRUE(testing::run(scene, state, 120, [&](int) {
    return std::pair{scene.initial_controls, InstrumentPoses{}};
  }));
  EXPECT_LT(testing::max_displacement(state, rest, scene.bodies.tongue.first, scene.bodies.tongue.count), 1e-3);
}

TEST(PatientMesh, APatientEpiglottisIsLaidOnItsMidSurfaceAndKeepsItsBase) {
  const AirwayScene& procedural = coarse_term_scene();
  schema::SceneDescription description = shipped_scene("term-coarse");
  description.patient_meshes = {as_patient_file(procedural.anatomy.part(Part::epiglottis).mesh, Part::epiglottis,
                                                geometry::MeshFormat::stl, {1, 2, 3})};
  const AirwayScene scene = build_airway_scene(description);
  // Its own mesh gives the preset's leaf: the same particles (two layers on the mid-plane), the same tip.
  EXPECT_NEAR(static_cast<double>(scene.bodies.epiglottis.count), procedural.bodies.epiglottis.count,
              0.25 * procedural.bodies.epiglottis.count)
      << scene.bodies.epiglottis.count << " vs " << procedural.bodies.epiglottis.count;
  EXPECT_LT((scene.anatomy.landmarks.epiglottis_tip_m - procedural.anatomy.landmarks.epiglottis_tip_m).norm(), 0.5e-3);
  // Every particle lies within 0.35 spacings (the layers' offset) of the leaf, i.e. on its mid-surface.
  const double h = scene.anatomy.parameters.particle_spacing_m;
  for (std::int32_t i = scene.bodies.epiglottis.first; i < scene.bodies.epiglottis.end(); ++i)
    EXPECT_LT(
        scene.anatomy.signed_distance(Part::epiglottis, scene.model.rest_positions_m[static_cast<std::size_t>(i)]),
        0.36 * h);
  sim::State state = sim::initial_state(scene.model);
  const std::vector<Vector3d> rest = state.positions_m;
  ASSERT_TRUE(testing::run(scene, state, 60, [&](int) {
    return std::pair{scene.initial_controls, InstrumentPoses{}};
  }));
  EXPECT_LT(testing::max_displacement(state, rest, scene.bodies.epiglottis.first, scene.bodies.epiglottis.count), 1e-3)
      << "held at its base under gravity";
}

TEST(PatientMesh, PatientLandmarksReplaceThePresets) {
  schema::SceneDescription description = shipped_scene("term-coarse");
  schema::PatientLandmarks& marks = description.patient_landmarks;
  marks.glottis_points_m = std::array<schema::PatientLandmarks::Point, 3>{
      {{0.010, 0.0, -0.005}, {0.008, 0.0015, -0.006}, {0.008, -0.0015, -0.006}}};
  marks.airway_box_m = schema::PatientLandmarks::TubeBox{{0.005, 0.0, -0.008}, {-0.019, 0.0, -0.014}, 0.0033};
  const AirwayScene scene = build_airway_scene(description);
  const Landmarks& m = scene.anatomy.landmarks;
  EXPECT_EQ(m.glottis_points_m[1], Vector3d(0.008, 0.0015, -0.006));
  EXPECT_LT((m.glottis_center_m - Vector3d(26.0 / 3 * 1e-3, 0.0, -17.0 / 3 * 1e-3)).norm(), 1e-15);
  // The box is the segment's: its ends and midpoint inside, a radius and a bit off the axis outside.
  const Vector3d from(0.005, 0.0, -0.008), to(-0.019, 0.0, -0.014);
  const Vector3d side = (to - from).cross(Vector3d::UnitY()).normalized();
  EXPECT_TRUE(m.airway_box.contains(0.5 * (from + to)));
  EXPECT_TRUE(m.airway_box.contains(from + 0.999 * (to - from) + 0.0032 * side));
  EXPECT_FALSE(m.airway_box.contains(0.5 * (from + to) + 0.0034 * side));
  EXPECT_FALSE(m.airway_box.contains(to + 0.0005 * (to - from).normalized()));
  // Unlisted landmarks stay the preset's.
  EXPECT_EQ(m.epiglottis_tip_m, coarse_term_scene().anatomy.landmarks.epiglottis_tip_m);
  EXPECT_EQ(m.esophagus_box.pose.position, coarse_term_scene().anatomy.landmarks.esophagus_box.pose.position);
}

TEST(PatientMesh, BrokenMeshesAndUnreplaceablePartsFailNamingTheFile) {
  const geometry::MeshData& tongue = coarse_term_scene().anatomy.part(Part::tongue).mesh;
  schema::PatientMesh file = as_patient_file(tongue, Part::tongue, geometry::MeshFormat::obj, {0, 0, 0});

  geometry::MeshData holed = tongue;
  holed.triangles.pop_back();
  holed.triangle_labels.clear();
  schema::PatientMesh with_hole = file;
  for (Vector3d& v : holed.vertices) v *= 1e3;
  with_hole.bytes = geometry::write_mesh(holed, geometry::MeshFormat::obj);
  EXPECT_EQ(build_error(with_hole),
            "tongue.obj: the tongue mesh is not watertight: 3 boundary edges (holes); close it before export");

  schema::PatientMesh in_metres = file;
  in_metres.metres_per_unit = 1.0;
  // 32 mm of tongue read as metres.
  EXPECT_NE(build_error(in_metres).find("tongue.obj: the tongue mesh is 32 m across in the anatomy frame, outside "
                                        "[1 mm, 30 cm]: check its units"),
            std::string::npos)
      << build_error(in_metres);

  schema::PatientMesh tissue = file;
  tissue.part = "body_tissue";
  EXPECT_NE(build_error(tissue).find("the part 'body_tissue' cannot be replaced by a mesh"), std::string::npos);
  schema::PatientMesh spleen = file;
  spleen.part = "spleen";
  EXPECT_EQ(build_error(spleen), "tongue.obj: 'spleen' is not a part label (nor airway_lumen)");
  schema::PatientMesh garbage = file;
  garbage.bytes = "this is no mesh";
  EXPECT_NE(build_error(garbage).find("tongue.obj: not a readable obj mesh"), std::string::npos);
}

TEST(PatientMesh, AMeshWoundInwardIsTurnedOutward) {
  geometry::MeshData tongue = coarse_term_scene().anatomy.part(Part::tongue).mesh;
  const double volume = geometry::check_mesh(tongue).volume_m3;
  for (Eigen::Vector3i& t : tongue.triangles) std::swap(t[0], t[1]);
  const PartReplacement replacement =
      read_patient_mesh(as_patient_file(tongue, Part::tongue, geometry::MeshFormat::stl, {0, 0, 0}));
  const geometry::MeshCheck check = geometry::check_mesh(replacement.mesh);
  EXPECT_TRUE(check.watertight());
  EXPECT_NEAR(check.volume_m3 / volume, 1.0, 1e-6);
}
}  // namespace
}  // namespace eti::airway
