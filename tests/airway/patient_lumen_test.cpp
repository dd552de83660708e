// A patient's airway lumen in place of the preset's tubes: the body tissue grows around it at the preset's wall
// thickness. The preset's own lumen, exported and read back, gives the preset's tissue back; a narrower trachea moves
// its wall inward by as much; a lumen that leaves out a landmark is refused naming the file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <numeric>
#include <random>
#include <set>
#include <tuple>

#include "airway_test_util.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_check.hpp"

namespace eti::airway {
namespace {
using Eigen::Vector3d;
using testing::as_patient_file;
using testing::coarse_term_lumen_scene;
using testing::coarse_term_scene;
using testing::shipped_scene;

constexpr double kExportCell_m = 0.00075;

std::set<std::tuple<long, long, long>> lattice_keys(const AirwayScene& scene, const ParticleRange& range) {
  std::set<std::tuple<long, long, long>> keys;
  for (std::int32_t i = range.first; i < range.end(); ++i) {
    const Vector3d q = 1e5 * scene.model.rest_positions_m[static_cast<std::size_t>(i)];  // 10-um keys
    keys.insert({std::lround(q.x()), std::lround(q.y()), std::lround(q.z())});
  }
  return keys;
}

std::string build_error(schema::SceneDescription description) {
  try {
    build_airway_scene(description);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

schema::SceneDescription with_lumen(const geometry::MeshData& lumen_m, bool saliva = false) {
  schema::SceneDescription description = shipped_scene("term-coarse");
  description.version = "1.2";
  description.difficulty.saliva = saliva;
  description.patient_meshes = {
      as_patient_file(lumen_m, std::string(kAirwayLumenLabel), geometry::MeshFormat::stl, {0.0, 0.0, 0.0})};
  return description;
}

TEST(PatientLumen, ThePresetsLumenIsClosedAndOutward) {
  const geometry::MeshData lumen = airway_lumen_mesh(coarse_term_scene().anatomy, kExportCell_m);
  const geometry::MeshCheck check = geometry::check_mesh(lumen);
  EXPECT_TRUE(check.watertight());
  EXPECT_EQ(check.degenerate_triangles, 0);
  // The tubes' volume: oral 8.5 mm x ~6 cm, pharynx, larynx, trachea 2.8 x 40 mm, esophagus 3 x 45 mm: 20-30 ml.
  EXPECT_GT(check.volume_m3, 15e-6);
  EXPECT_LT(check.volume_m3, 35e-6);
  const Landmarks& marks = coarse_term_scene().anatomy.landmarks;
  for (const Vector3d& inside :
       {marks.mouth_entry_m, marks.glottis_center_m, marks.airway_box.pose.position, marks.esophagus_box.pose.position})
    EXPECT_LT(coarse_term_scene().anatomy.lumen_signed_distance(inside), -0.001);
}

TEST(PatientLumen, ThePresetsOwnLumenReadBackGivesThePresetsTissue) {
  const AirwayScene& procedural = coarse_term_scene();
  const AirwayScene& patient = coarse_term_lumen_scene();
  const Anatomy& a = procedural.anatomy;
  const Anatomy& b = patient.anatomy;
  // The lumen's distance outside it (where the walls are) agrees to a fraction of a millimetre: marching tetrahedra
  // at 0.75 mm and the 1-mm grid of its distance round the tubes' creases.
  std::mt19937 rng(5);
  geometry::Aabb box;
  for (const Vector3d& v : a.part(Part::body_tissue).mesh.vertices) box.expand(v);
  std::uniform_real_distribution<double> x(box.min.x(), box.max.x()), y(box.min.y(), box.max.y()),
      z(box.min.z(), box.max.z());
  double worst_m = 0.0, squares = 0.0;
  int near = 0, tissue_points = 0, tissue_disagree = 0;
  for (int i = 0; i < 100000; ++i) {
    const Vector3d p(x(rng), y(rng), z(rng));
    const double preset = a.lumen_signed_distance(p);
    if (preset > 0.0 && preset < 0.006) {
      const double error = b.lumen_signed_distance(p) - preset;
      worst_m = std::max(worst_m, std::abs(error));
      squares += error * error;
      ++near;
    }
    const bool in_preset = a.signed_distance(Part::body_tissue, p) < 0.0;
    tissue_points += in_preset;
    tissue_disagree += in_preset != (b.signed_distance(Part::body_tissue, p) < 0.0);
  }
  std::printf("lumen outside (0-6 mm): rms %.3f mm, worst %.3f mm over %d points; tissue: %d of %d points differ\n",
              1e3 * std::sqrt(squares / near), 1e3 * worst_m, near, tissue_disagree, tissue_points);
  EXPECT_LT(std::sqrt(squares / near), 0.05e-3);
  EXPECT_LT(worst_m, 0.5e-3);
  EXPECT_LT(static_cast<double>(tissue_disagree) / tissue_points, 0.02);

  // The same lattice, so the same particles but for the few the round trip moves across a wall's surface.
  const auto ratio = [](std::int32_t b_count, std::int32_t a_count) { return static_cast<double>(b_count) / a_count; };
  std::printf("tissue %d vs %d (pinned %zu vs %zu), skull %d vs %d, mandible %d vs %d, neck %d vs %d\n",
              patient.bodies.tissue.count, procedural.bodies.tissue.count, patient.bodies.pinned_tissue.size(),
              procedural.bodies.pinned_tissue.size(), patient.bodies.skull.count, procedural.bodies.skull.count,
              patient.bodies.mandible.count, procedural.bodies.mandible.count, patient.bodies.neck.count,
              procedural.bodies.neck.count);
  EXPECT_NEAR(ratio(patient.bodies.tissue.count, procedural.bodies.tissue.count), 1.0, 0.03);
  EXPECT_NEAR(static_cast<double>(patient.bodies.pinned_tissue.size()) / procedural.bodies.pinned_tissue.size(), 1.0,
              0.03);
  EXPECT_NEAR(ratio(patient.bodies.skull.count, procedural.bodies.skull.count), 1.0, 0.03);
  EXPECT_EQ(patient.bodies.tongue.count, procedural.bodies.tongue.count);
  const auto preset_keys = lattice_keys(procedural, procedural.bodies.tissue);
  const auto patient_keys = lattice_keys(patient, patient.bodies.tissue);
  std::size_t shared = 0;
  for (const auto& key : patient_keys) shared += preset_keys.count(key);
  EXPECT_GT(static_cast<double>(shared) / preset_keys.size(), 0.97) << shared << " of " << preset_keys.size();

  // The trachea and esophagus walls below the glottis are split by the nearer centreline: about the preset's.
  for (const Part part : {Part::trachea, Part::esophagus}) {
    const double preset_volume = geometry::check_mesh(a.part(part).mesh).volume_m3;
    const double patient_volume = geometry::check_mesh(b.part(part).mesh).volume_m3;
    EXPECT_NEAR(patient_volume / preset_volume, 1.0, 0.1) << part_label(part);
  }
}

TEST(PatientLumen, ThePresetsOwnLumenHoldsStillUnderGravity) {
  const AirwayScene& scene = coarse_term_lumen_scene();
  sim::State state = sim::initial_state(scene.model);
  const std::vector<Vector3d> rest = state.positions_m;
  ASSERT_TRUE(testing::run(scene, state, 120, [&](int) {
    return std::pair{scene.initial_controls, InstrumentPoses{}};
  }));
  EXPECT_LT(testing::max_displacement(state, rest, scene.bodies.tissue.first, scene.bodies.tissue.count), 1.5e-3);
  EXPECT_LT(testing::max_displacement(state, rest, scene.bodies.tongue.first, scene.bodies.tongue.count), 1e-3);
}

// Subglottic stenosis: the trachea's lumen 0.75 of the preset's radius. The tissue grows around the narrower lumen, so
// the wall's particles sit nearer the axis by about the quarter radius the lumen lost (0.7 mm of 2.8).
TEST(PatientLumen, ANarrowerTracheaMovesItsWallInward) {
  // On term-default's 1.4-mm lattice: on term-coarse's 2 mm the tracheal wall's free layer (its 3.15 mm less the
  // pinned 1.2 spacings) is thinner than a spacing, and whether a lattice row falls in it depends on the radius.
  schema::SceneDescription fine = shipped_scene("term-coarse");
  fine.resolution.particle_spacing_m = 0.0014;
  const AirwayScene procedural = build_airway_scene(fine);
  const Landmarks& marks = procedural.anatomy.landmarks;
  const Vector3d axis = marks.airway_box.pose.rotate(Vector3d::UnitX());
  const Vector3d origin = marks.glottis_center_m;
  const Vector3d esophagus_axis = marks.esophagus_box.pose.rotate(Vector3d::UnitX());
  const auto radial = [&](const Vector3d& p, const Vector3d& from, const Vector3d& along) {
    const Vector3d d = p - from;
    return Vector3d(d - d.dot(along) * along);
  };
  const double start_x = origin.x() - 0.006;  // below the glottis and the larynx' tube
  geometry::MeshData lumen = airway_lumen_mesh(procedural.anatomy, kExportCell_m);
  for (Vector3d& v : lumen.vertices) {
    if (v.x() > start_x) continue;
    const Vector3d off_trachea = radial(v, origin, axis);
    if (off_trachea.norm() > radial(v, marks.esophagus_box.pose.position, esophagus_axis).norm()) continue;
    v -= 0.25 * off_trachea;
  }
  ASSERT_TRUE(geometry::check_mesh(lumen).watertight());
  schema::SceneDescription stenosed_description = with_lumen(lumen);
  stenosed_description.resolution = fine.resolution;
  const AirwayScene stenosed = build_airway_scene(stenosed_description);
  const double r = procedural.anatomy.parameters.trachea_inner_radius_m;
  // Along rays from the axis at three stations and eight directions: where the lumen ends and where the wall around it
  // ends (the first sign change outward, found to 0.01 mm).
  const Vector3d side = axis.cross(Vector3d::UnitY()).normalized(), up = axis.cross(side);
  const auto crossing = [&](const std::function<double(const Vector3d&)>& field, const Vector3d& centre,
                            const Vector3d& direction, double from_m, bool inside_first) {
    for (double t = from_m; t < 0.015; t += 1e-5)
      if ((field(centre + t * direction) < 0.0) != inside_first) return t;
    return 1.0;
  };
  double worst_lumen_m = 0.0, worst_wall_m = 0.0;
  for (const double below : {0.012, 0.018, 0.024}) {
    const Vector3d centre = origin + below * axis;
    for (int k = 0; k < 8; ++k) {
      const double angle = k * std::numbers::pi / 4.0;
      const Vector3d direction = std::cos(angle) * side + std::sin(angle) * up;
      const auto lumen_of = [](const Anatomy& anatomy) {
        return [&anatomy](const Vector3d& p) { return anatomy.lumen_signed_distance(p); };
      };
      const auto tissue_of = [](const Anatomy& anatomy) {
        return [&anatomy](const Vector3d& p) { return anatomy.signed_distance(Part::body_tissue, p); };
      };
      const double preset_lumen = crossing(lumen_of(procedural.anatomy), centre, direction, 0.0, true);
      const double narrow_lumen = crossing(lumen_of(stenosed.anatomy), centre, direction, 0.0, true);
      const double preset_wall = crossing(tissue_of(procedural.anatomy), centre, direction, preset_lumen + 1e-4, true);
      const double narrow_wall = crossing(tissue_of(stenosed.anatomy), centre, direction, narrow_lumen + 1e-4, true);
      worst_lumen_m = std::max(worst_lumen_m, std::abs(narrow_lumen - 0.75 * preset_lumen));
      // The wall keeps its thickness: its outer surface moves in with the lumen.
      worst_wall_m = std::max(worst_wall_m, std::abs((narrow_wall - narrow_lumen) - (preset_wall - preset_lumen)));
      EXPECT_NEAR(preset_lumen, r, 0.05e-3);
    }
  }
  std::printf("stenosis: lumen radius within %.3f mm of 0.75 r, wall thickness within %.3f mm of the preset's\n",
              1e3 * worst_lumen_m, 1e3 * worst_wall_m);
  EXPECT_LT(worst_lumen_m, 0.15e-3);
  EXPECT_LT(worst_wall_m, 0.25e-3);

  // No tissue particle in the narrowed lumen; the wall's particles (8-30 mm below the glottis) nearer the axis.
  int in_lumen = 0;
  for (std::int32_t i = stenosed.bodies.tissue.first; i < stenosed.bodies.tissue.end(); ++i)
    in_lumen +=
        stenosed.anatomy.lumen_signed_distance(stenosed.model.rest_positions_m[static_cast<std::size_t>(i)]) < 0;
  EXPECT_EQ(in_lumen, 0);
  const auto wall_particles = [&](const AirwayScene& scene) {
    std::vector<double> radii;
    for (std::int32_t i = scene.bodies.tissue.first; i < scene.bodies.tissue.end(); ++i) {
      const Vector3d& p = scene.model.rest_positions_m[static_cast<std::size_t>(i)];
      const double along = (p - origin).dot(axis);
      if (along < 0.008 || along > 0.030) continue;
      const double off = radial(p, origin, axis).norm();
      if (off > radial(p, marks.esophagus_box.pose.position, esophagus_axis).norm()) continue;
      radii.push_back(off);
    }
    return radii;
  };
  const std::vector<double> preset_radii = wall_particles(procedural), narrow_radii = wall_particles(stenosed);
  const auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
  std::printf("tracheal wall particles: %zu -> %zu; nearest the axis %.2f -> %.2f mm, mean %.2f -> %.2f mm\n",
              preset_radii.size(), narrow_radii.size(),
              1e3 * *std::min_element(preset_radii.begin(), preset_radii.end()),
              1e3 * *std::min_element(narrow_radii.begin(), narrow_radii.end()), 1e3 * mean(preset_radii),
              1e3 * mean(narrow_radii));
  // The wall, as thick as before around a lumen 0.7 mm narrower: its particles 0.7 mm nearer the axis on average,
  // and as many as its cross-section's area ((2 r + w) w) has lattice points.
  EXPECT_NEAR(mean(preset_radii) - mean(narrow_radii), 0.25 * r, 0.25e-3);
  const double w = procedural.anatomy.parameters.wall_thickness_m * 0.7;
  const double area_ratio = (2.0 * 0.75 * r + w) / (2.0 * r + w);
  EXPECT_NEAR(static_cast<double>(narrow_radii.size()) / preset_radii.size(), area_ratio, 0.1);
}

// A patient with a narrower oral cavity (0.6 of the preset's radius from outside the lips to 1 cm short of the
// oropharynx, blended back over the next centimetre): the preset's salivary ducts, 2-2.5 mm inside the preset's oral
// wall, are outside it and move to 1 mm inside it; saliva leaves at the lumen's distal end caps, and what is emitted
// stays in the lumen.
TEST(PatientLumen, SalivaIsEmittedInsideAPatientsNarrowerMouthAndLeavesAtItsEnds) {
  const AirwayScene& procedural_dry = coarse_term_scene();
  const Landmarks& marks = procedural_dry.anatomy.landmarks;
  const Vector3d lips = marks.oral_axis.pivot_m, along = marks.oral_axis.direction;
  const double oral_length_m = (marks.pharyngeal_axis.pivot_m - lips).dot(along);
  geometry::MeshData lumen = airway_lumen_mesh(procedural_dry.anatomy, kExportCell_m);
  for (Vector3d& v : lumen.vertices) {
    const double s = (v - lips).dot(along);
    const double blend = std::clamp((s - (oral_length_m - 0.02)) / 0.01, 0.0, 1.0);
    const double factor = 0.6 + 0.4 * blend;
    const Vector3d axis_point = lips + s * along;
    v = axis_point + factor * (v - axis_point);
  }
  ASSERT_TRUE(geometry::check_mesh(lumen).watertight());
  schema::SceneDescription procedural_description = shipped_scene("term-coarse");
  procedural_description.difficulty.saliva = true;
  const AirwayScene procedural = build_airway_scene(procedural_description);
  const AirwayScene patient = build_airway_scene(with_lumen(lumen, true));

  const auto& preset_ducts = procedural.anatomy.landmarks.salivary_glands_m;
  const auto& patient_ducts = patient.anatomy.landmarks.salivary_glands_m;
  ASSERT_EQ(patient_ducts.size(), preset_ducts.size());
  for (std::size_t g = 0; g < preset_ducts.size(); ++g) {
    const double before_m = patient.anatomy.lumen_signed_distance(preset_ducts[g]);
    const double after_m = patient.anatomy.lumen_signed_distance(patient_ducts[g]);
    const double moved_m = (patient_ducts[g] - preset_ducts[g]).norm();
    std::printf("duct %zu: %.2f mm outside the patient's lumen, moved %.2f mm to %.2f mm inside\n", g, 1e3 * before_m,
                1e3 * moved_m, -1e3 * after_m);
    EXPECT_GT(before_m, 0.0) << "the narrower mouth leaves the preset's duct out";
    EXPECT_NEAR(after_m, -0.001, 0.1e-3);
    EXPECT_NEAR(moved_m, before_m + 0.001, 0.2e-3) << "straight in along the distance's gradient";
  }

  const auto sinks = [](const AirwayScene& scene) {
    const sim::State state = sim::initial_state(scene.model);
    return make_step_inputs(scene, state, scene.initial_controls, InstrumentPoses{}).fluid_removals;
  };
  const auto preset_sinks = sinks(procedural), patient_sinks = sinks(patient);
  ASSERT_EQ(preset_sinks.size(), 2u);
  ASSERT_EQ(patient_sinks.size(), 2u);
  for (std::size_t s = 0; s < 2; ++s) {
    // The end cap's centre lies on the axis, short of the rounded end by less than its radius (2.8-3 mm).
    const double apart_m = (patient_sinks[s].centre_m - preset_sinks[s].centre_m).norm();
    std::printf("sink %zu: %.2f mm from the tube's end\n", s, 1e3 * apart_m);
    EXPECT_LT(apart_m, 0.003);
    EXPECT_EQ(patient_sinks[s].radius_m, preset_sinks[s].radius_m);
  }

  sim::State state = sim::initial_state(patient.model);
  const int frames = 180;
  int worst_outside = 0;
  ASSERT_TRUE(testing::run(
      patient, state, frames,
      [](int) {
        return std::pair{Controls{}, InstrumentPoses{}};
      },
      [&](const sim::State& s) { worst_outside = std::max(worst_outside, testing::saliva_outside_lumen(patient, s)); }))
      << state.failure;
  std::int64_t active = 0;
  for (const auto& counters : state.emitter_counters) active += counters.active;
  std::printf("saliva in the narrower mouth: %lld active after %d frames, at most %d outside the lumen\n",
              static_cast<long long>(active), frames, worst_outside);
  EXPECT_GT(active, 80);
  EXPECT_EQ(worst_outside, 0);
}

TEST(PatientLumen, ALumenThatLeavesOutALandmarkOrIsGivenTwiceIsRefused) {
  geometry::MeshData lumen = airway_lumen_mesh(coarse_term_scene().anatomy, kExportCell_m);
  geometry::MeshData shifted = lumen;
  for (Vector3d& v : shifted.vertices) v.z() += 0.012;  // 12 mm anterior: a registration left out
  const std::string error = build_error(with_lumen(shifted));
  EXPECT_NE(error.find("airway_lumen.stl: the airway_lumen mesh leaves out the "), std::string::npos) << error;
  EXPECT_NE(error.find("register it to the preset's frame"), std::string::npos) << error;

  geometry::MeshData holed = lumen;
  holed.triangles.pop_back();
  EXPECT_EQ(
      build_error(with_lumen(holed)),
      "airway_lumen.stl: the airway_lumen mesh is not watertight: 3 boundary edges (holes); close it before export");

  schema::SceneDescription twice = with_lumen(lumen);
  twice.patient_meshes.push_back(twice.patient_meshes.front());
  EXPECT_EQ(build_error(twice), "airway_lumen.stl: the airway_lumen is given twice");

  schema::SceneDescription tissue = with_lumen(lumen);
  tissue.patient_meshes.front().part = "body_tissue";
  EXPECT_NE(build_error(tissue).find("the part 'body_tissue' cannot be replaced by a mesh"), std::string::npos);
  EXPECT_NE(build_error(tissue).find("the tissue follows an airway_lumen mesh"), std::string::npos);
}
}  // namespace
}  // namespace eti::airway
