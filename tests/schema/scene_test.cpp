// The scene description reader: the shipped scenes parse, and each kind of malformed scene is a one-line error.
#include "eti/schema/scene.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "eti/common/error.hpp"

namespace eti {
namespace {
using nlohmann::json;

std::string error_of(const std::string& text) {
  try {
    schema::parse_scene(text, "s.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

json default_scene() { return json::parse(schema::builtin_scene_text("term-default")); }

TEST(Scene, BuiltinScenesParse) {
  const auto term = schema::parse_scene(schema::builtin_scene_text("term-default"), "term");
  EXPECT_EQ(term.name, "term-default");
  EXPECT_EQ(term.patient_preset, "term");
  EXPECT_DOUBLE_EQ(term.patient_mass_kg, 3.5);
  EXPECT_EQ(term.solver.substeps, 8);
  EXPECT_DOUBLE_EQ(term.head_elevation.max_deg, 30.0);
  EXPECT_DOUBLE_EQ(term.jaw_opening.max_deg, 35.0);
  ASSERT_TRUE(term.laryngoscope.has_value());
  EXPECT_EQ(term.laryngoscope->blade, "miller-1");
  EXPECT_FALSE(term.suction.has_value());
  EXPECT_FALSE(term.difficulty.saliva);

  const auto preterm = schema::parse_scene(schema::builtin_scene_text("preterm-difficult"), "preterm");
  EXPECT_EQ(preterm.laryngoscope->blade, "miller-0");
  EXPECT_DOUBLE_EQ(preterm.ett->inner_diameter_mm, 2.5);
  EXPECT_TRUE(preterm.difficulty.saliva);
  EXPECT_TRUE(preterm.suction.has_value());
}

TEST(Scene, UnknownBuiltinIsNamed) {
  EXPECT_THROW(schema::builtin_scene_text("adult"), Error);
  EXPECT_THROW(schema::load_scene_text("/no/such/scene.json"), Error);
}

TEST(Scene, MalformedScenesGiveOneLineErrors) {
  EXPECT_EQ(error_of("{ not json"), "s.json: scene is not valid JSON (byte 4)");
  EXPECT_NE(error_of("{\"seed\": 1e309}").find("s.json: scene is not valid JSON ("), std::string::npos)
      << "a number out of range (fuzz/regressions/scene_json/)";

  json scene = default_scene();
  scene["solver"]["substeps"] = 0;
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene key 'solver.substeps' is 0, outside [1, 10000]");

  scene = default_scene();
  scene["solver"]["dt_s"] = "fast";
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene key 'solver.dt_s' should be a number");

  scene = default_scene();
  scene["patient"]["preset"] = "adult";
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene key 'patient.preset' is 'adult', not one of [\"term\",\"preterm\"]");

  scene = default_scene();
  scene["solver"]["substep"] = 4;
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene key 'solver.substep' is not a known key");

  scene = default_scene();
  scene["controls"]["jaw_opening_deg"]["initial"] = 40.0;
  scene["controls"]["jaw_opening_deg"]["max"] = 35.0;
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene key 'controls.jaw_opening_deg' has initial outside [min, max]");

  scene = default_scene();
  scene["version"] = "2.0";
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene version 2.0 is not readable by this tool (1.x)");

  scene = default_scene();
  scene.erase("patient");
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene key 'patient' is missing");

  scene = default_scene();
  scene["probes"].push_back("xray");
  EXPECT_NE(error_of(scene.dump()).find("scene key 'probes' holds \"xray\""), std::string::npos);
}
TEST(Scene, HapticTissueStiffnessIsReadWithDefaultsAndLimits) {
  json scene = default_scene();
  ASSERT_TRUE(scene.contains("haptics"));
  scene["haptics"].erase("tissue_stiffness_N_per_m");
  const schema::SceneDescription defaults = schema::parse_scene(scene.dump(), "s.json");
  ASSERT_TRUE(defaults.haptics);
  EXPECT_EQ(defaults.haptics->tissue_stiffness.body_N_per_m, 150.0);
  EXPECT_EQ(defaults.haptics->tissue_stiffness.tongue_N_per_m, 100.0);
  EXPECT_EQ(defaults.haptics->tissue_stiffness.epiglottis_N_per_m, 300.0);
  EXPECT_EQ(defaults.haptics->tissue_stiffness.gum_N_per_m, 1000.0);

  scene["haptics"]["tissue_stiffness_N_per_m"] = {{"body", 210.5}, {"epiglottis", 0.0}};
  const schema::SceneDescription read = schema::parse_scene(scene.dump(), "s.json");
  EXPECT_EQ(read.haptics->tissue_stiffness.body_N_per_m, 210.5);
  EXPECT_EQ(read.haptics->tissue_stiffness.tongue_N_per_m, 100.0);  // absent: the default
  EXPECT_EQ(read.haptics->tissue_stiffness.epiglottis_N_per_m, 0.0);

  // The gums' stiffness: declared by the built-in scenes, read from version 1.3 on, the default without a haptics
  // block.
  for (const std::string& name : schema::builtin_scene_names())
    EXPECT_EQ(schema::tissue_stiffness(schema::parse_scene(schema::builtin_scene_text(name), name)).gum_N_per_m, 1000.0)
        << name;
  scene["haptics"]["tissue_stiffness_N_per_m"] = {{"gum", 2500.0}};
  EXPECT_EQ(schema::tissue_stiffness(schema::parse_scene(scene.dump(), "s.json")).gum_N_per_m, 2500.0);
  json older = scene;
  older["version"] = "1.2";
  EXPECT_EQ(error_of(older.dump()),
            "s.json: scene key 'haptics.tissue_stiffness_N_per_m.gum' needs scene version 1.3 or later");
  older.erase("haptics");
  EXPECT_EQ(schema::tissue_stiffness(schema::parse_scene(older.dump(), "s.json")).gum_N_per_m, 1000.0);

  scene["haptics"]["tissue_stiffness_N_per_m"] = {{"tongue", -1.0}};
  EXPECT_EQ(error_of(scene.dump()),
            "s.json: scene key 'haptics.tissue_stiffness_N_per_m.tongue' is -1, outside [0, 100000]");
  scene["haptics"]["tissue_stiffness_N_per_m"] = {{"lips", 10.0}};
  EXPECT_EQ(error_of(scene.dump()), "s.json: scene key 'haptics.tissue_stiffness_N_per_m.lips' is not a known key");
}
}  // namespace
}  // namespace eti
