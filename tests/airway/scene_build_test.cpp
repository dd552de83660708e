// The compiled scene: bodies, frames, shapes and render meshes the description asks for.
#include <gtest/gtest.h>

#include <chrono>

#include "airway_test_util.hpp"
#include "eti/airway/scene.hpp"

namespace eti::airway {
namespace {
using testing::term_scene;

TEST(AirwayScene, TermSceneHasTheDeclaredBodies) {
  const AirwayScene& scene = term_scene();
  const BodyRanges& b = scene.bodies;
  std::printf(
      "particles %zu: skull %d mandible %d neck %d tissue %d (pinned %zu) epiglottis %d tongue %d ett %d "
      "saliva %d; clusters tissue %d tongue %d; tongue springs %zu; distances %zu\n",
      scene.model.particle_count(), b.skull.count, b.mandible.count, b.neck.count, b.tissue.count,
      b.pinned_tissue.size(), b.epiglottis.count, b.tongue.count, b.ett.count, b.saliva.count, b.tissue_clusters.count,
      b.tongue_clusters.count, b.tongue_attachments.size(), scene.model.distances.size());
  EXPECT_GE(scene.model.particle_count(), 10000u);
  EXPECT_GT(b.ett.count, 0);
  EXPECT_EQ(b.saliva.count, 0) << "term-default declares no saliva";
  EXPECT_GE(scene.frames.laryngoscope, 0);
  EXPECT_GE(scene.frames.ett_connector, 0);
  EXPECT_EQ(scene.frames.suction, -1) << "term-default declares no suction catheter";
  EXPECT_EQ(scene.shapes.blade_capsules.size(), 3u);
  EXPECT_EQ(scene.meshes.size(), static_cast<std::size_t>(kPartCount));
  for (const RenderMesh& mesh : scene.meshes)
    if (mesh.rigid_frame < 0) {
      EXPECT_EQ(mesh.skinning.vertex_count(), mesh.rest_mesh.vertices.size());
    }
}

TEST(AirwayScene, StepsAtRestWithoutFailing) {
  const AirwayScene& scene = term_scene();
  sim::State state = sim::initial_state(scene.model);
  const auto start = std::chrono::steady_clock::now();
  for (int f = 0; f < 30; ++f)
    ASSERT_EQ(sim::step(scene.model, state, make_step_inputs(scene, state, {}, {})), sim::SolverStatus::ok)
        << state.failure;
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / 30;
  std::printf("%.2f ms per frame (last: total %.2f, collisions %.2f, constraints %.2f, velocities %.2f)\n", ms,
              state.timing.total_ms, state.timing.collision_detection_ms, state.timing.constraints_ms,
              state.timing.velocity_update_ms);
}
}  // namespace
}  // namespace eti::airway
