// The scene's resolution key: the same anatomy on a coarser lattice, read strictly, shipped as scenes/term-coarse.json.
#include <gtest/gtest.h>

#include <string>

#include "airway_test_util.hpp"
#include "eti/common/error.hpp"

namespace eti::airway {
namespace {
using testing::coarse_term_scene;
using testing::term_scene;

std::string term_text_with(const std::string& resolution_json) {
  std::string text(schema::builtin_scene_text("term-default"));
  const std::string anchor = "\"difficulty\":";
  text.insert(text.find(anchor), "\"resolution\": " + resolution_json + ",\n  ");
  return text;
}

std::string error_of(const std::string& text, bool build) {
  try {
    const schema::SceneDescription description = schema::parse_scene(text, "s.json");
    if (build) build_airway_scene(description);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(AirwayResolution, TermCoarseIsTheTermAnatomyOnATwoMillimetreLattice) {
  const schema::SceneDescription coarse = testing::shipped_scene("term-coarse");
  EXPECT_DOUBLE_EQ(coarse.resolution.particle_spacing_m, 0.002);
  const AirwayScene& fine = term_scene();
  const AirwayScene& scene = coarse_term_scene();
  EXPECT_DOUBLE_EQ(scene.anatomy.parameters.particle_spacing_m, 0.002);
  EXPECT_DOUBLE_EQ(fine.anatomy.parameters.particle_spacing_m, 0.0014);
  // Counts fall with the cube of the spacing ((1.4 / 2)^3 = 0.34); the bodies, boxes and meshes stay.
  const double tissue_ratio = static_cast<double>(scene.bodies.tissue.count) / fine.bodies.tissue.count;
  const double tongue_ratio = static_cast<double>(scene.bodies.tongue.count) / fine.bodies.tongue.count;
  std::printf("term %zu particles, term-coarse %zu (tissue x%.3f, tongue x%.3f)\n", fine.model.particle_count(),
              scene.model.particle_count(), tissue_ratio, tongue_ratio);
  EXPECT_GT(tissue_ratio, 0.25);
  EXPECT_LT(tissue_ratio, 0.45);
  EXPECT_GT(tongue_ratio, 0.25);
  EXPECT_LT(tongue_ratio, 0.45);
  EXPECT_LT(scene.model.particle_count(), fine.model.particle_count() / 2);
  EXPECT_EQ(scene.meshes.size(), fine.meshes.size());
  EXPECT_EQ(scene.model.shapes.size(), fine.model.shapes.size());
  EXPECT_EQ(scene.bodies.ett.count, fine.bodies.ett.count) << "the tube keeps its own spacing";
  EXPECT_NEAR((scene.anatomy.landmarks.glottis_center_m - fine.anatomy.landmarks.glottis_center_m).norm(), 0.0, 1e-12);
  EXPECT_GT(scene.bodies.tongue_attachments.size(), 10u);
  EXPECT_GT(scene.bodies.tissue_clusters.count, 50);
}

TEST(AirwayResolution, SpacingScaleMultipliesThePresetsSpacing) {
  const schema::SceneDescription description =
      schema::parse_scene(term_text_with(R"({"spacing_scale": 1.5})"), "scaled.json");
  EXPECT_DOUBLE_EQ(description.resolution.spacing_scale, 1.5);
  const AirwayScene scene = build_airway_scene(description);
  EXPECT_NEAR(scene.anatomy.parameters.particle_spacing_m, 0.0021, 1e-15);
  // The build option (what tests pass) wins over the file's key.
  SceneBuildOptions options;
  options.particle_spacing_m = 0.0025;
  EXPECT_DOUBLE_EQ(build_airway_scene(description, options).anatomy.parameters.particle_spacing_m, 0.0025);
}

TEST(AirwayResolution, BadResolutionsAreOneLineErrors) {
  EXPECT_EQ(error_of(term_text_with(R"({"particle_spacing_mm": 2, "spacing_scale": 1.5})"), false),
            "s.json: scene key 'resolution' should give particle_spacing_mm or spacing_scale, not both");
  EXPECT_EQ(error_of(term_text_with(R"({"particle_spacing_mm": -1})"), false),
            "s.json: scene key 'resolution.particle_spacing_mm' is -1, outside [0.5, 4]");
  EXPECT_EQ(error_of(term_text_with(R"({"spacing_scale": 0.1})"), false),
            "s.json: scene key 'resolution.spacing_scale' is 0.1, outside [0.5, 3]");
  EXPECT_EQ(error_of(term_text_with(R"({"spacing": 2})"), false),
            "s.json: scene key 'resolution.spacing' is not a known key");
  EXPECT_EQ(error_of(term_text_with(R"({"particle_spacing_mm": 3.5})"), true),
            "scene: particle spacing 3.5 mm (resolution.particle_spacing_mm) is outside [0.5, 3] mm");
  EXPECT_EQ(error_of(term_text_with(R"({"spacing_scale": 2.5})"), true),
            "scene: particle spacing 3.5 mm (resolution.spacing_scale x the preset's) is outside [0.5, 3] mm");
}
}  // namespace
}  // namespace eti::airway
