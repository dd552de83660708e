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
        const Pose& head = s.frame_poses[static_cast<std::size_t>(scene.frames.head)];
        int outside = 0;
        for (std::int32_t i = scene.bodies.saliva.first; i < scene.bodies.saliva.end(); ++i) {
          const auto k = static_cast<std::size_t>(i);
          if (!s.particle_active[k]) continue;
          const double d = std::min(scene.anatomy.lumen_signed_distance(head.inverse_apply(s.positions_m[k])),
                                    scene.anatomy.lumen_signed_distance(s.positions_m[k]));
          worst_depth_m = std::max(worst_depth_m, d);
          if (d > scene.anatomy.parameters.particle_spacing_m) ++outside;
        }
        worst_outside = std::max(worst_outside, outside);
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
}  // namespace
}  // namespace eti::airway
