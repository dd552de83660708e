// Patient meshes in a scene file: a file reference is embedded (bytes exact, path relative to the scene file), the
// embedded form is read back with units and registration, and each malformed entry is a one-line error.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "eti/common/base64.hpp"
#include "eti/common/error.hpp"
#include "eti/schema/scene.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using nlohmann::json;

json scene_with_meshes(const json& meshes) {
  json scene = json::parse(schema::builtin_scene_text("term-default"));
  scene["version"] = "1.1";
  scene["haptics"]["tissue_stiffness_N_per_m"].erase("gum");  // a 1.3 key
  scene["patient"]["meshes"] = meshes;
  return scene;
}

std::string error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

std::string parse_error(const json& scene) {
  return error_of([&] { schema::parse_scene(scene.dump(), "s.json"); });
}

TEST(PatientMeshScene, Base64RoundTripsEveryByteValue) {
  std::string bytes;
  for (int i = 0; i < 256; ++i) bytes.push_back(static_cast<char>(i));
  for (std::size_t n : {0u, 1u, 2u, 3u, 4u, 255u, 256u})
    EXPECT_EQ(base64_decode(base64_encode(bytes.substr(0, n))), bytes.substr(0, n)) << n;
  EXPECT_EQ(base64_encode("Man"), "TWFu");  // RFC 4648 examples
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  EXPECT_EQ(base64_encode("f"), "Zg==");
  EXPECT_THROW(base64_decode("abc"), Error);
  EXPECT_THROW(base64_decode("ab!="), Error);
}

TEST(PatientMeshScene, AFileReferenceIsEmbeddedRelativeToTheSceneFile) {
  test::TempDir dir;
  std::filesystem::create_directories(dir / "seg");
  std::string bytes = "solid x\n";
  bytes.push_back('\0');
  bytes += "\xff binary tail";
  std::ofstream(dir / "seg" / "Tongue.STL", std::ios::binary) << bytes;
  const json meshes = json::array({{{"part", "tongue"},
                                    {"file", "seg/Tongue.STL"},
                                    {"units", "cm"},
                                    {"registration", {{0, -1, 0, 10}, {1, 0, 0, 20}, {0, 0, 1, 30}, {0, 0, 0, 1}}}}});
  std::ofstream(dir / "scene.json") << scene_with_meshes(meshes).dump(2);

  const std::string text = schema::load_scene_text((dir / "scene.json").string());
  EXPECT_EQ(text.find("\"file\""), std::string::npos);
  const schema::SceneDescription scene = schema::parse_scene(text, "scene.json");
  ASSERT_EQ(scene.patient_meshes.size(), 1u);
  const schema::PatientMesh& mesh = scene.patient_meshes[0];
  EXPECT_EQ(mesh.part, "tongue");
  EXPECT_EQ(mesh.format, "stl");
  EXPECT_EQ(mesh.file_name, "Tongue.STL");
  EXPECT_EQ(mesh.bytes, bytes) << "byte for byte, NUL and 0xff included";
  EXPECT_EQ(mesh.metres_per_unit, 1e-2);
  EXPECT_EQ(mesh.registration[1], -1.0);
  EXPECT_EQ(mesh.registration[3], 10.0);
  EXPECT_EQ(mesh.registration[11], 30.0);
  // A scene without file references comes back as it was, byte for byte (the built-in scenes' logs are unchanged).
  const std::string plain(schema::builtin_scene_text("term-coarse"));
  EXPECT_EQ(schema::embed_mesh_files(plain, dir.path(), "x"), plain);
}

TEST(PatientMeshScene, MissingFilesAndUnknownExtensionsNameTheKey) {
  test::TempDir dir;
  std::ofstream(dir / "mandible.vtk") << "x";
  const auto embed = [&](const json& meshes) {
    return error_of([&] { schema::embed_mesh_files(scene_with_meshes(meshes).dump(), dir.path(), "s.json"); });
  };
  EXPECT_EQ(embed(json::array({{{"part", "tongue"}, {"file", "nowhere.stl"}}})),
            "s.json: scene key 'patient.meshes[0].file': cannot read '" + (dir / "nowhere.stl").string() + "'");
  EXPECT_NE(embed(json::array({{{"part", "mandible"}, {"file", "mandible.vtk"}}})).find("is not an .obj, .stl or .ply"),
            std::string::npos);
}

TEST(PatientMeshScene, MalformedEntriesAreOneLineErrors) {
  const json good = {{"part", "tongue"},
                     {"embedded", {{"format", "stl"}, {"file_name", "t.stl"}, {"base64", base64_encode("abc")}}}};
  EXPECT_EQ(schema::parse_scene(scene_with_meshes(json::array({good})).dump(), "s").patient_meshes.at(0).bytes, "abc");
  EXPECT_EQ(
      schema::parse_scene(scene_with_meshes(json::array({good})).dump(), "s").patient_meshes.at(0).metres_per_unit,
      1e-3)
      << "mm by default";

  json old = scene_with_meshes(json::array({good}));
  old["version"] = "1.0";
  EXPECT_EQ(parse_error(old), "s.json: scene key 'patient.meshes' needs scene version 1.1 or later");

  json twice = scene_with_meshes(json::array({good, good}));
  EXPECT_EQ(parse_error(twice), "s.json: scene key 'patient.meshes[1].part' 'tongue' is given twice");

  json unembedded = good;
  unembedded["file"] = "t.stl";
  EXPECT_NE(parse_error(scene_with_meshes(json::array({unembedded}))).find("is a file reference"), std::string::npos);

  json bad_units = good;
  bad_units["units"] = "inch";
  EXPECT_NE(parse_error(scene_with_meshes(json::array({bad_units}))).find("'patient.meshes[0].units' is 'inch'"),
            std::string::npos);

  json bad_base64 = good;
  bad_base64["embedded"]["base64"] = "abc";
  EXPECT_NE(parse_error(scene_with_meshes(json::array({bad_base64}))).find("is not valid base64"), std::string::npos);

  const auto with_registration = [&](const json& matrix) {
    json entry = good;
    entry["registration"] = matrix;
    return parse_error(scene_with_meshes(json::array({entry})));
  };
  EXPECT_NE(
      with_registration({{2, 0, 0, 0}, {0, 2, 0, 0}, {0, 0, 2, 0}, {0, 0, 0, 1}}).find("is not a rigid transform"),
      std::string::npos);
  EXPECT_NE(with_registration({{-1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}).find("is a mirror"),
            std::string::npos);
  EXPECT_NE(with_registration({{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 1, 1}}).find("last row [0, 0, 0, 1]"),
            std::string::npos);
  EXPECT_NE(with_registration({{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}).find("should be a 4x4 matrix"), std::string::npos);
}
TEST(PatientMeshScene, AnAirwayLumenNeedsSceneVersion1_2) {
  const json embedded = {{"format", "stl"}, {"file_name", "lumen.stl"}, {"base64", base64_encode("solid x\n")}};
  json scene = scene_with_meshes(json::array({{{"part", "airway_lumen"}, {"embedded", embedded}}}));
  EXPECT_EQ(parse_error(scene),
            "s.json: scene key 'patient.meshes[0].part' 'airway_lumen' needs scene version 1.2 or later");
  scene["version"] = "1.2";
  const schema::SceneDescription description = schema::parse_scene(scene.dump(), "s.json");
  ASSERT_EQ(description.patient_meshes.size(), 1u);
  EXPECT_EQ(description.patient_meshes[0].part, "airway_lumen");
  EXPECT_EQ(description.patient_meshes[0].bytes, "solid x\n");
  scene["version"] = "1.9";  // a later minor version of the same major is read
  EXPECT_EQ(schema::parse_scene(scene.dump(), "s.json").patient_meshes.size(), 1u);
}

TEST(PatientMeshScene, LandmarksAreReadInMillimetresAndChecked) {
  json scene = json::parse(schema::builtin_scene_text("term-default"));
  scene["version"] = "1.1";
  scene["haptics"]["tissue_stiffness_N_per_m"].erase("gum");  // a 1.3 key
  scene["patient"]["landmarks_mm"] = {{"glottis_points", {{10, 0, -5}, {8, 1.5, -6}, {8, -1.5, -6}}},
                                      {"epiglottis_tip", {14, 0, -2}},
                                      {"airway_box", {{"from", {5, 0, -8}}, {"to", {-19, 0, -14}}, {"radius", 3.3}}}};
  const auto landmarks = schema::parse_scene(scene.dump(), "s").patient_landmarks;
  ASSERT_TRUE(landmarks.glottis_points_m && landmarks.epiglottis_tip_m && landmarks.airway_box_m);
  EXPECT_EQ((*landmarks.glottis_points_m)[1][1], 1.5e-3);
  EXPECT_EQ((*landmarks.epiglottis_tip_m)[0], 14e-3);
  EXPECT_EQ(landmarks.airway_box_m->to_m[0], -19e-3);
  EXPECT_EQ(landmarks.airway_box_m->radius_m, 3.3e-3);
  EXPECT_FALSE(landmarks.uvula_tip_m || landmarks.esophagus_box_m);

  json collinear = scene;
  collinear["patient"]["landmarks_mm"]["glottis_points"] = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_NE(parse_error(collinear).find("'patient.landmarks_mm.glottis_points' are (nearly) collinear"),
            std::string::npos);
  json far = scene;
  far["patient"]["landmarks_mm"]["epiglottis_tip"] = {900, 0, 0};
  EXPECT_NE(parse_error(far).find("within 500 mm of the neck joint"), std::string::npos);
  json point_box = scene;
  point_box["patient"]["landmarks_mm"]["airway_box"]["to"] = {5, 0, -8.5};
  EXPECT_NE(parse_error(point_box).find("'patient.landmarks_mm.airway_box.to' is within 1 mm of 'from'"),
            std::string::npos);
  json no_radius = scene;
  no_radius["patient"]["landmarks_mm"]["airway_box"].erase("radius");
  EXPECT_NE(parse_error(no_radius).find("'patient.landmarks_mm.airway_box.radius' is missing"), std::string::npos);
  json unknown = scene;
  unknown["patient"]["landmarks_mm"]["carina"] = {0, 0, 0};
  EXPECT_NE(parse_error(unknown).find("'patient.landmarks_mm.carina' is not a known key"), std::string::npos);
  json old = scene;
  old["version"] = "1.0";
  EXPECT_EQ(parse_error(old), "s.json: scene key 'patient.landmarks_mm' needs scene version 1.1 or later");
}
}  // namespace
}  // namespace eti
