// The synthetic operator's planned laryngoscope (no tremor, no wander, no slips): once the epiglottis is lifted and
// the view found, the blade light meets the glottis plane at the skill's glottic view along the long axis (seed
// 5.7's % glottic opening), so recorded trials can expose the glottis; before and during the lift the blade looks
// past its posterior end (opening 0): the glottis comes into view from below as the aim rises.
#include <gtest/gtest.h>

#include "eti/airway/scene.hpp"
#include "eti/interaction/probes.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/schema/scene.hpp"

namespace eti {
namespace {
double planned_opening(const airway::AirwayScene& scene, const recorder::SyntheticOperator& op,
                       const recorder::OperatorScene& view, double t_s) {
  const auto& g = view.landmarks.glottis_points_m;
  const interaction::GlottisPivots pivots{g[0], g[1], 0.5 * (g[1] + g[2])};
  const geometry::Pose light = op.scope_pose(t_s) * scene.laryngoscope->tip_camera;
  return interaction::glottic_opening_fraction(pivots, light.position,
                                               light.rotate(Eigen::Vector3d::UnitX()).normalized());
}

TEST(OperatorView, LiftedBladeSeesTheSkillsShareOfTheGlottis) {
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(
      schema::load_scene_text(std::string(ETI_SOURCE_DIR) + "/scenes/term-coarse.json"), "term-coarse"));
  for (const char* preset : {"novice", "expert"}) {
    auto skill = recorder::operator_preset(preset);
    skill.wander_rad = 0.0;
    skill.slips_per_attempt = 0.0;
    const recorder::OperatorScene view = recorder::make_operator_scene(scene, skill);
    const recorder::SyntheticOperator op(view, skill, 5);
    const auto& last = op.plan().attempts.back();
    ASSERT_TRUE(last.intubates);
    EXPECT_NEAR(planned_opening(scene, op, view, last.hold_s), skill.glottic_view, 1e-9) << preset;
    EXPECT_EQ(planned_opening(scene, op, view, 0.5 * (last.insert_s + last.lift_s)), 0.0) << preset << " before lift";
    EXPECT_EQ(planned_opening(scene, op, view, 0.5 * (last.lift_s + last.search_s)), 0.0) << preset << " lifting";
    if (op.plan().attempts.size() > 1) {
      const auto& first = op.plan().attempts.front();
      EXPECT_NEAR(planned_opening(scene, op, view, first.hold_s), 0.5 * skill.glottic_view, 1e-9) << preset;
    }
  }
}
}  // namespace
}  // namespace eti
namespace eti {
TEST(Scratch, Dump) {
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(
      schema::load_scene_text(std::string(ETI_SOURCE_DIR) + "/scenes/term-default.json"), "term-default"));
  for (double pivot : {0.0, 0.3}) {
    auto skill = recorder::operator_preset("expert");
    skill.gum_pivot = pivot;
    const recorder::OperatorScene view = recorder::make_operator_scene(scene, skill);
    const recorder::SyntheticOperator op(view, skill, 2);
    const auto& a = op.plan().attempts.back();
    std::printf("pivot %.1f search %.2f hold %.2f withdraw %.2f\n", pivot, a.search_s, a.hold_s, a.withdraw_s);
    for (double t = a.search_s; t < a.withdraw_s; t += 0.5)
      std::printf("%.2f %.3f\n", t, planned_opening(scene, op, view, t));
  }
}
}  // namespace eti
