// The ETI scene recorded with the synthetic operator on the coarse term airway (scenes/term-coarse.json): short
// trials replay bit for bit. With the virtual-coupling laryngoscope (the shipped scenes) the log carries the proxy
// pose, the rigid layer's probes and the 1 kHz lock-step haptic stream; with either coupling a replay can start from
// any snapshot, which holds the whole trial state.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "eti/airway/scene.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/geometry/mesh_io.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/recorder/verify.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/schema/trial_log_reader.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
std::string coarse_scene_text() {
  return schema::load_scene_text(std::string(ETI_SOURCE_DIR) + "/scenes/term-coarse.json");
}

recorder::RecordResult record_expert(const std::filesystem::path& path, const std::string& scene_text, int frames,
                                     int snapshot_every_frames = 8) {
  auto simulation = recorder::make_simulation(scene_text);
  const auto skill = recorder::operator_preset("expert");
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(scene_text, "scene"));
  recorder::SyntheticOperator source(recorder::make_operator_scene(scene, skill), skill, 5);
  recorder::RecordOptions options;
  options.scene_text = scene_text;
  options.max_duration_s = frames / 60.0;
  options.snapshot_every_frames = snapshot_every_frames;
  return recorder::record_trial(path, *simulation, source, options);
}

TEST(AirwayRecord, VirtualCouplingTrialLogsEveryProbeAndReplaysBitForBit) {
  test::TempDir dir;
  const auto result = record_expert(dir / "expert.h5", coarse_scene_text(), 24);
  EXPECT_EQ(result.frames, 24);
  const auto report = schema::validate_trial_log(result.path);
  ASSERT_TRUE(report.ok()) << report.issues.at(0).message;
  {
    h5::Handle file = h5::open_file_read(result.path);
    const hid_t root = file.get();
    EXPECT_EQ(h5::dataset_shape(root, "frames/controls/head_angle_rad").at(0), 24u);
    EXPECT_EQ(h5::dataset_shape(root, "inputs/scope_tracker/device_time_s").at(0), 48u) << "120 Hz over 0.4 s";
    EXPECT_EQ(h5::dataset_shape(root, "inputs/hand_controller/activation").at(1), 4u);
    for (const char* probe : {"probes/gum_force_N", "probes/gum_penetration_m", "probes/sightline_label"})
      EXPECT_EQ(h5::dataset_shape(root, probe).at(0), 24u) << probe;
    EXPECT_EQ(h5::dataset_shape(root, "probes/sightline_hit_m").at(1), 3u);
    EXPECT_EQ(h5::read_string_list(root, "probes/labels").at(9), "glottis");
    // The lock-step loop: one tick per millisecond of trial, at k * 1 ms exactly.
    const auto haptic_time = h5::read_dataset<double>(root, "haptic/time_s");
    ASSERT_EQ(haptic_time.size(), 400u) << "24 frames of 1/60 s at 1 kHz";
    EXPECT_EQ(haptic_time.front(), 1e-3);
    EXPECT_EQ(haptic_time.back(), 400 * 1e-3);
    // The proxy is placed at the first sensor pose (no spring-loaded jump) and then trails it by well under a
    // millimetre while the blade is still outside the mouth.
    const auto kinematic = h5::read_dataset<double>(root, "frames/instruments/laryngoscope/kinematic_position_m");
    const auto proxy = h5::read_dataset<double>(root, "frames/instruments/laryngoscope/proxy_position_m");
    double max_gap_m = 0.0;
    for (size_t i = 0; i < kinematic.size(); i += 3)
      max_gap_m = std::max(max_gap_m, std::hypot(kinematic[i] - proxy[i], kinematic[i + 1] - proxy[i + 1],
                                                 kinematic[i + 2] - proxy[i + 2]));
    EXPECT_GT(max_gap_m, 0.0) << "the proxy is a dynamic body, not a copy of the sensor";
    EXPECT_LT(max_gap_m, 1e-3);
    // Snapshot bytes deflate to about a third, and the finished log is a compacted copy: no space left behind by
    // the chunks each flush compressed again.
    h5::Handle blob = h5::open_dataset(root, "snapshots/blob");
    const double blob_bytes = static_cast<double>(h5::dataset_shape(root, "snapshots/blob").at(0));
    EXPECT_LT(static_cast<double>(H5Dget_storage_size(blob.get())), 0.4 * blob_bytes);
    EXPECT_LT(static_cast<double>(std::filesystem::file_size(result.path)), 0.5 * blob_bytes);
  }
  const auto from_start = recorder::verify_log(result.path, recorder::make_simulation, {1, std::nullopt, {}});
  EXPECT_TRUE(from_start.identical) << from_start.message;
  EXPECT_EQ(from_start.frames_checked, 24);
  EXPECT_NE(from_start.message.find("400 haptic ticks"), std::string::npos) << from_start.message;
  // The snapshots hold the whole trial (proxy, haptics, controls): --from starts at the nearest, at 2 threads here.
  const auto from_time = recorder::verify_log(result.path, recorder::make_simulation, {2, 20.0 / 60.0, {}});
  EXPECT_TRUE(from_time.identical) << from_time.message;
  EXPECT_EQ(from_time.snapshot_tick, 15);
  EXPECT_EQ(from_time.frames_checked, 8);
}

// With the blade in the mouth (proxy, contacts, soft force and haptics all under way), a restore of a snapshot gives
// back the same state and a replay from it is the recording's, haptic ticks included.
TEST(AirwayRecord, AVirtualCouplingTrialContinuesFromASnapshotWithTheBladeInTheMouth) {
  test::TempDir dir;
  const std::string scene_text = coarse_scene_text();
  const auto result = record_expert(dir / "expert.h5", scene_text, 420, 60);
  ASSERT_EQ(result.frames, 420);
  h5::Handle file = h5::open_file_read(result.path);
  const auto in_mouth = h5::read_dataset<double>(file.get(), "probes/blade_in_mouth");
  const auto proxy = h5::read_dataset<double>(file.get(), "frames/instruments/laryngoscope/proxy_position_m");
  const auto kinematic = h5::read_dataset<double>(file.get(), "frames/instruments/laryngoscope/kinematic_position_m");
  ASSERT_EQ(in_mouth.at(359), 1.0) << "the expert's blade is in the mouth at the snapshot";
  const std::size_t at = 3 * 359;
  EXPECT_GT(std::hypot(proxy[at] - kinematic[at], proxy[at + 1] - kinematic[at + 1], proxy[at + 2] - kinematic[at + 2]),
            0.0)
      << "the proxy is not a copy of the sensor there";

  const schema::TrialLogReader reader(result.path);
  const schema::SnapshotIndex index = reader.snapshot_index();
  ASSERT_EQ(index.ticks.size(), 7u);
  const std::vector<std::uint8_t> bytes = reader.snapshot_bytes(index, 5);
  auto restored = recorder::make_simulation(scene_text);
  EXPECT_THROW(restored->restore(bytes), eti::Error) << "its rest positions are those of an earlier snapshot";
  restored->restore(bytes, recorder::earlier_snapshots(reader, index));
  const std::vector<std::uint8_t> whole = restored->snapshot();
  EXPECT_LT(bytes.size() + 9 * 1000, whole.size()) << "the logged snapshot refers to an earlier one's sections";
  auto again = recorder::make_simulation(scene_text);
  again->restore(whole);
  EXPECT_TRUE(again->trial_state() == restored->trial_state()) << "restore, then snapshot, then restore";
  EXPECT_EQ(again->snapshot(), whole);

  const auto from_snapshot = recorder::verify_log(result.path, recorder::make_simulation, {1, 6.05, {}});
  EXPECT_TRUE(from_snapshot.identical) << from_snapshot.message;
  EXPECT_EQ(from_snapshot.snapshot_tick, 359);
  EXPECT_EQ(from_snapshot.frames_checked, 60);
}

// A log whose snapshots are of another format (an older eti's) still verifies bit for bit, from its first frame, and
// says that its snapshots were not compared.
TEST(AirwayRecord, SnapshotsOfAnotherFormatAreSkippedAndSaidSo) {
  test::TempDir dir;
  const auto result = record_expert(dir / "expert.h5", coarse_scene_text(), 130, 60);
  {
    h5::Handle file = h5::open_file_write(result.path);
    h5::write_attribute(h5::open_group(file.get(), "snapshots").get(), "format", "eti-trial-state-1");
  }
  const auto verified = recorder::verify_log(result.path, recorder::make_simulation, {1, 1.5, {}});
  EXPECT_TRUE(verified.identical) << verified.message;
  EXPECT_EQ(verified.snapshot_tick, -1) << "no snapshot of this format is read";
  EXPECT_EQ(verified.frames_checked, 130);
  EXPECT_NE(verified.message.find("its snapshots (eti-trial-state-1) are of a format this eti does not read"),
            std::string::npos)
      << verified.message;
}

// Patient meshes are part of the log: recorded from a scene file naming mesh files (a mandible and the airway lumen the
// tissue grows around), the trial verifies bit for bit after the files are gone.
TEST(AirwayRecord, PatientMeshesTravelInTheLogAndReplayWithoutTheirFiles) {
  test::TempDir dir;
  const airway::AirwayScene procedural =
      airway::build_airway_scene(schema::parse_scene(coarse_scene_text(), "term-coarse"));
  geometry::MeshData mandible_mm = procedural.anatomy.part(airway::Part::mandible).mesh;
  for (Eigen::Vector3d& v : mandible_mm.vertices) v *= 1e3;
  mandible_mm.triangle_labels.clear();
  std::filesystem::create_directories(dir / "segmentation");
  write_text_atomically(dir / "segmentation" / "mandible.stl",
                        geometry::write_mesh(mandible_mm, geometry::MeshFormat::stl));
  geometry::MeshData lumen_mm = airway::airway_lumen_mesh(procedural.anatomy, 0.001);
  for (Eigen::Vector3d& v : lumen_mm.vertices) v *= 1e3;
  lumen_mm.triangle_labels.clear();
  write_text_atomically(dir / "segmentation" / "lumen.ply", geometry::write_mesh(lumen_mm, geometry::MeshFormat::ply));
  nlohmann::json scene = nlohmann::json::parse(coarse_scene_text());
  scene["version"] = "1.3";
  scene["patient"]["meshes"] = {{{"part", "mandible"}, {"file", "segmentation/mandible.stl"}, {"units", "mm"}},
                                {{"part", "airway_lumen"}, {"file", "segmentation/lumen.ply"}, {"units", "mm"}}};
  write_text_atomically(dir / "patient.json", scene.dump(2));

  const std::string text = schema::load_scene_text((dir / "patient.json").string());
  std::filesystem::remove_all(dir / "segmentation");
  const auto result = record_expert(dir / "patient.h5", text, 12);
  EXPECT_EQ(result.frames, 12);
  const auto verified = recorder::verify_log(result.path, recorder::make_simulation, {1, std::nullopt, {}});
  EXPECT_TRUE(verified.identical) << verified.message;
  EXPECT_EQ(verified.frames_checked, 12);
  h5::Handle file = h5::open_file_read(result.path);
  const auto logged = schema::parse_scene(h5::read_string_dataset(file.get(), "scene/text"), "log");
  ASSERT_EQ(logged.patient_meshes.size(), 2u);
  EXPECT_EQ(logged.patient_meshes[0].file_name, "mandible.stl");
  EXPECT_EQ(logged.patient_meshes[0].bytes.size(), 84 + 50 * mandible_mm.triangles.size()) << "binary STL, whole";
  EXPECT_EQ(logged.patient_meshes[1].part, "airway_lumen");
  EXPECT_EQ(logged.patient_meshes[1].bytes, geometry::write_mesh(lumen_mm, geometry::MeshFormat::ply));
  // The logged scene's lumen is the mesh's (its distance at the glottis is the 1-mm grid's, not the tubes').
  const airway::AirwayScene patient = airway::build_airway_scene(logged);
  const Eigen::Vector3d glottis = procedural.anatomy.landmarks.glottis_center_m;
  const double mesh_m = patient.anatomy.lumen_signed_distance(glottis);
  const double tubes_m = procedural.anatomy.lumen_signed_distance(glottis);
  EXPECT_LT(mesh_m, 0.0);
  EXPECT_GT(std::abs(mesh_m - tubes_m), 1e-6) << mesh_m << " vs " << tubes_m;
  EXPECT_LT(std::abs(mesh_m - tubes_m), 1e-3);
}

TEST(AirwayRecord, DirectCouplingTrialReplaysFromASnapshot) {
  test::TempDir dir;
  std::string scene_text = coarse_scene_text();
  const auto at = scene_text.find("\"virtual\"");
  ASSERT_NE(at, std::string::npos);
  scene_text.replace(at, 9, "\"direct\"");
  const auto result = record_expert(dir / "direct.h5", scene_text, 24);
  {
    h5::Handle file = h5::open_file_read(result.path);
    EXPECT_FALSE(h5::exists(file.get(), "probes/gum_force_N"));
    EXPECT_FALSE(h5::exists(file.get(), "haptic"));
  }
  const auto from_snapshot = recorder::verify_log(result.path, recorder::make_simulation, {2, 20.0 / 60.0, {}});
  EXPECT_TRUE(from_snapshot.identical) << from_snapshot.message;
  EXPECT_EQ(from_snapshot.snapshot_tick, 15);
  EXPECT_EQ(from_snapshot.frames_checked, 8);
}
}  // namespace
}  // namespace eti
