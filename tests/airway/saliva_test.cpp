// Saliva stays inside the lumen: emitted at the salivary ducts, held by the inward-offset body SDF.
#include <gtest/gtest.h>

#include "../../sim/airway/src/anatomy_layout.hpp"
#include "airway_test_util.hpp"

namespace eti::airway {
namespace {
using Eigen::Vector3d;

TEST(AirwaySaliva, StaysInsideTheLumen) {
  // preterm-difficult (saliva on) at 1.5 x its spacing (1.8 mm).
  schema::SceneDescription description = testing::builtin("preterm-difficult");
  description.resolution.spacing_scale = 1.5;
  const AirwayScene scene = build_airway_scene(description);
  ASSERT_GT(scene.bodies.saliva.count, 0);
  sim::State state = sim::initial_state(scene.model);
  const int frames = 300;
  int worst_outside = 0;
  double worst_depth_m = 0.0;
  ASSERT_TRUE(testing::run(
      scene, state, frames,
      [](int) {
        return std::pair{Controls{}, InstrumentPoses{}};
      },
      [&](const sim::State& s) {
        worst_outside = std::max(worst_outside, testing::saliva_outside_lumen(scene, s, &worst_depth_m));
      }))
      << state.failure;
  std::int64_t active = 0;
  for (const auto& counters : state.emitter_counters) active += counters.active;
  std::printf(
      "saliva: %lld active after %d frames, at most %d more than a spacing outside the lumen (deepest %.2f mm)\n",
      static_cast<long long>(active), frames, worst_outside, 1e3 * worst_depth_m);
  EXPECT_GT(active, 100);
  EXPECT_EQ(worst_outside, 0);
}

// term-default at its own resolution and solver settings (8 substeps x 2 iterations) with saliva on, started as a
// trial starts (`eti bench scene-settings`): the jaw opens fully and the head rises to half its range over 1 s.
// Before the lumen shell followed the head, the saliva squeezed between the table-frame shell and the raised head's
// walls was shot out of the mouth at about 1 m/s: 30 particles out by 2.5 s (the first at 1 s), 108 by 5 s.
TEST(AirwaySaliva, StaysInsideTheLumenWhileTheHeadRisesAtFullResolution) {
  schema::SceneDescription description = testing::builtin("term-default");
  description.difficulty.saliva = true;
  const AirwayScene scene = build_airway_scene(description);
  ASSERT_EQ(scene.model.settings.substeps, 8);
  ASSERT_EQ(scene.model.settings.iterations, 2);
  sim::State state = sim::initial_state(scene.model);
  const int frames = 150;
  int worst_outside = 0;
  ASSERT_TRUE(testing::run(
      scene, state, frames,
      [&](int f) {
        const double ramp = std::min(1.0, (f + 1) / 60.0);
        Controls controls;
        controls.jaw_opening_rad = ramp * scene.limits.jaw_opening.max_rad;
        controls.head_elevation_rad = ramp * 0.5 * scene.limits.head_elevation.max_rad;
        return std::pair{controls, InstrumentPoses{}};
      },
      [&](const sim::State& s) { worst_outside = std::max(worst_outside, testing::saliva_outside_lumen(scene, s)); }))
      << state.failure;
  std::int64_t active = 0;
  for (const auto& counters : state.emitter_counters) active += counters.active;
  std::printf("term-default 8 x 2, head rising: %lld saliva active after %d frames, at most %d outside the lumen\n",
              static_cast<long long>(active), frames, worst_outside);
  EXPECT_GT(active, 80);
  EXPECT_EQ(worst_outside, 0);
}
}  // namespace
}  // namespace eti::airway
