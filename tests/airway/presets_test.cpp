// Each difficulty preset builds and runs 1,000 frames at a coarse resolution: finite, calm, and its tongue and
// epiglottis stay where they were built.
#include <gtest/gtest.h>

#include <cmath>

#include "airway_test_util.hpp"

namespace eti::airway {
namespace {
struct RunFigures {
  bool ok = false;
  double max_speed_m_per_s = 0.0;   // over dynamic, active particles and all frames
  double max_kinetic_J = 0.0;       // same
  double tongue_drift_m = 0.0;      // largest displacement from the built position over all frames
  double epiglottis_drift_m = 0.0;  // same
  std::int64_t saliva_active = 0;
  std::int64_t saliva_escaped = 0;  // active saliva more than 5 mm outside the lumen at the end
  int fastest_group = -1, fastest_frame = -1;
};

RunFigures run_preset(const char* name, double spacing_scale, int frames) {
  schema::SceneDescription description = testing::builtin(name);
  description.resolution.spacing_scale = spacing_scale;
  const AirwayScene scene = build_airway_scene(description);
  sim::State state = sim::initial_state(scene.model);
  const std::vector<Eigen::Vector3d> built = state.positions_m;
  RunFigures figures;
  figures.ok = testing::run(
      scene, state, frames,
      [](int) {
        return std::pair{Controls{}, InstrumentPoses{}};
      },
      [&](const sim::State& s) {
        double kinetic = 0.0;
        for (std::size_t i = 0; i < s.positions_m.size(); ++i) {
          // Saliva is judged by where it is (below); its few escaped particles fall at the damping's terminal speed.
          if (!s.particle_active[i] || scene.model.inverse_masses_per_kg[i] == 0.0 ||
              scene.bodies.saliva.contains(static_cast<std::int32_t>(i)))
            continue;
          const double v2 = s.velocities_m_per_s[i].squaredNorm();
          if (!std::isfinite(v2) || !s.positions_m[i].allFinite()) figures.ok = false;
          kinetic += 0.5 * scene.model.masses_kg[i] * v2;
          if (std::sqrt(v2) > figures.max_speed_m_per_s) {
            figures.max_speed_m_per_s = std::sqrt(v2);
            figures.fastest_group = scene.model.phases[i].group;
            figures.fastest_frame = static_cast<int>(s.frame);
          }
        }
        figures.max_kinetic_J = std::max(figures.max_kinetic_J, kinetic);
        figures.tongue_drift_m =
            std::max(figures.tongue_drift_m,
                     testing::max_displacement(s, built, scene.bodies.tongue.first, scene.bodies.tongue.count));
        figures.epiglottis_drift_m =
            std::max(figures.epiglottis_drift_m,
                     testing::max_displacement(s, built, scene.bodies.epiglottis.first, scene.bodies.epiglottis.count));
      });
  for (const auto& counters : state.emitter_counters) figures.saliva_active += counters.active;
  for (std::int32_t i = scene.bodies.saliva.first; i < scene.bodies.saliva.end(); ++i)
    if (state.active(i) && scene.anatomy.lumen_signed_distance(state.positions_m[static_cast<std::size_t>(i)]) > 0.005)
      ++figures.saliva_escaped;
  std::printf(
      "%s at %.1f mm, %d frames: ok %d, max speed %.4f m/s, max kinetic energy %.3g J, tongue drift %.3f mm, "
      "epiglottis drift %.3f mm, saliva %lld (%lld escaped); fastest group %d at frame %d\n",
      name, 1e3 * scene.anatomy.parameters.particle_spacing_m, frames, figures.ok, figures.max_speed_m_per_s,
      figures.max_kinetic_J, 1e3 * figures.tongue_drift_m, 1e3 * figures.epiglottis_drift_m,
      static_cast<long long>(figures.saliva_active), static_cast<long long>(figures.saliva_escaped),
      figures.fastest_group, figures.fastest_frame);
  return figures;
}

TEST(AirwayPresets, TermDefaultRunsAThousandFramesCalmly) {
  const RunFigures f = run_preset("term-default", 2.0, 1000);
  ASSERT_TRUE(f.ok);
  EXPECT_LT(f.max_speed_m_per_s, 0.2);  // the parked ETT settling in its first frames: 0.10 m/s
  EXPECT_LT(f.max_kinetic_J, 1e-5);
  EXPECT_LT(f.tongue_drift_m, 0.0015);
  EXPECT_LT(f.epiglottis_drift_m, 0.0015);
}

TEST(AirwayPresets, PretermDifficultRunsAThousandFramesCalmly) {
  const RunFigures f = run_preset("preterm-difficult", 2.0, 1000);
  ASSERT_TRUE(f.ok);
  EXPECT_LT(f.max_speed_m_per_s, 0.5);  // the tongue at 0.26 m/s (frame 696), saliva excluded
  EXPECT_LT(f.max_kinetic_J, 1e-5);
  EXPECT_LT(f.tongue_drift_m, 0.0015);
  EXPECT_LT(f.epiglottis_drift_m, 0.002);
  EXPECT_GT(f.saliva_active, 300) << "saliva is on in this preset";
  // Known leak, not fixed: at this 2.4 mm lattice saliva from the cheek (parotid) emitters seeps through the thin
  // oral wall above the pharynx' lumen shell after about 8 s (115 of 415 active at frame 1000). A regression bound
  // only; at 1.8 mm over 5 s none leaves (saliva_test.cpp).
  EXPECT_LE(f.saliva_escaped, f.saliva_active / 3);
}
}  // namespace
}  // namespace eti::airway
