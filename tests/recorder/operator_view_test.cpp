// The synthetic operator's planned laryngoscope (no tremor): once the epiglottis is lifted, the blade light meets the
// glottis plane at the skill's glottic view along the long axis (seed 5.7's % glottic opening), so recorded trials
// can expose the glottis; before the lift the blade looks past it (opening 0).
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
    const auto skill = recorder::operator_preset(preset);
    const recorder::OperatorScene view = recorder::make_operator_scene(scene, skill);
    const recorder::SyntheticOperator op(view, skill, 5);
    const auto& last = op.plan().attempts.back();
    ASSERT_TRUE(last.intubates);
    EXPECT_NEAR(planned_opening(scene, op, view, last.search_s), skill.glottic_view, 1e-9) << preset;
    EXPECT_EQ(planned_opening(scene, op, view, 0.5 * (last.insert_s + last.lift_s)), 0.0) << preset << " before lift";
    if (op.plan().attempts.size() > 1) {
      const auto& first = op.plan().attempts.front();
      EXPECT_NEAR(planned_opening(scene, op, view, first.search_s), 0.5 * skill.glottic_view, 1e-9) << preset;
    }
  }
}
}  // namespace
}  // namespace eti
