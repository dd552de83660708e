// TrialLogWriter -> TrialLogReader round trips on every dataset kind, and one corrupt file per accessor family.
#include "eti/schema/trial_log_reader.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/trial_log_writer.hpp"
#include "trial_log_fixture.hpp"
#include "writer_meta.hpp"

namespace eti {
namespace {
using schema::Probe;

constexpr int kFrames = 5;

// Streams a log with one of each kind of dataset: meta, scene, a sensor with activations and a fixed matrix, frames,
// controls, an instrument with proxy poses, probes of each dtype and width, labels, events, haptic rows, snapshots.
void write_full_log(const std::filesystem::path& path) {
  schema::TrialLogWriter writer(path, test::writer_meta("R1", "S7", 0.01), R"({"name":"round trip"})");
  writer.add_group(
      "inputs/scope",
      {{"kind", std::string("em_tracker")}, {"rate_hz", 120.0}, {"activation_names", std::string("trigger,hinge")}});
  const auto device = writer.declare("inputs/scope/device_time_s"),
             receive = writer.declare("inputs/scope/receive_time_s");
  const auto sim_tick = writer.declare("inputs/scope/sim_tick"), position = writer.declare("inputs/scope/position_m");
  const auto orientation = writer.declare("inputs/scope/orientation_wxyz");
  const auto activation = writer.declare("inputs/scope/activation", 2);
  std::vector<double> matrix(16, 0.0);
  for (int i = 0; i < 4; ++i) matrix[5 * i] = 1.0 + i;
  writer.write_fixed("inputs/scope/world_from_device", matrix, {4, 4});
  const auto tick = writer.declare("frames/tick"), time = writer.declare("frames/time_s");
  const auto hash = writer.declare("frames/state_hash"), head = writer.declare("frames/controls/head_angle_rad");
  const auto jaw = writer.declare("frames/controls/jaw_angle_rad");
  const auto table = writer.declare("frames/controls/table_angle_rad");
  const auto kin_p = writer.declare("frames/instruments/laryngoscope/kinematic_position_m");
  const auto kin_q = writer.declare("frames/instruments/laryngoscope/kinematic_orientation_wxyz");
  const auto proxy_p = writer.declare("frames/instruments/laryngoscope/proxy_position_m");
  const auto proxy_q = writer.declare("frames/instruments/laryngoscope/proxy_orientation_wxyz");
  const auto depth = writer.declare(Probe::insertion_depth_m), tip = writer.declare(Probe::ett_tip_position_m);
  const auto in_mouth = writer.declare(Probe::blade_in_mouth), label = writer.declare(Probe::sightline_label);
  writer.write_strings("probes/labels", {"tongue", "epiglottis"});
  writer.add_group("haptic");
  const auto h_time = writer.declare("haptic/time_s"), h_force = writer.declare("haptic/force_N");
  const auto e_time = writer.declare("events/time_s"), e_tick = writer.declare("events/tick");
  const auto e_kind = writer.declare("events/kind"), e_value = writer.declare("events/value");
  writer.add_group("snapshots", {{"format", std::string("test-state-1")}});
  const auto s_tick = writer.declare("snapshots/tick"), s_offset = writer.declare("snapshots/offset_bytes");
  const auto s_size = writer.declare("snapshots/size_bytes"), s_hash = writer.declare("snapshots/state_hash");
  const auto blob = writer.declare("snapshots/blob");
  writer.start();
  for (int i = 0; i < kFrames; ++i) {
    const double t = 0.01 * (i + 1);
    writer.append(device, t - 0.001);
    writer.append(receive, t - 0.0005);
    writer.append(sim_tick, std::int64_t{i});
    writer.append(position, std::span<const double>(std::vector<double>{0.1 * i, 0.2, 0.3}));
    writer.append(orientation, std::span<const double>(std::vector<double>{1, 0, 0, 0}));
    writer.append(activation, std::span<const double>(std::vector<double>{i % 2 * 1.0, 0.5}));
    writer.append(tick, std::int64_t{i});
    writer.append(time, t);
    writer.append(hash, std::uint64_t{1000} + i);
    writer.append(head, 0.1 * i);
    writer.append(jaw, 0.2 * i);
    writer.append(table, -0.1 * i);
    writer.append(kin_p, std::span<const double>(std::vector<double>{1.0 * i, 2, 3}));
    writer.append(kin_q, std::span<const double>(std::vector<double>{0, 1, 0, 0}));
    writer.append(proxy_p, std::span<const double>(std::vector<double>{1.5 * i, 2, 3}));
    writer.append(proxy_q, std::span<const double>(std::vector<double>{0, 0, 1, 0}));
    writer.append(depth, 0.002 * i);
    writer.append(tip, std::span<const double>(std::vector<double>{0.01 * i, -0.01, 0.02}));
    writer.append(in_mouth, std::uint8_t(i >= 2 ? 1 : 0));
    writer.append(label, std::int32_t{i == 3 ? 1 : -1});
    writer.append(h_time, t);
    writer.append(h_force, std::span<const double>(std::vector<double>{0.5 * i, 0, -0.5}));
  }
  using schema::EventKind;
  for (auto [t, k, v] : {std::tuple{0.01, EventKind::trial_start, 0.0},
                         {0.03, EventKind::blade_insertion, 0.0},
                         {0.05, EventKind::outcome, double(code(schema::Outcome::trachea))}}) {
    writer.append(e_time, t);
    writer.append(e_tick, static_cast<std::int64_t>(t * 100 + 0.5) - 1);
    writer.append(e_kind, code(k));
    writer.append(e_value, v);
  }
  const std::vector<std::uint8_t> first = {1, 2, 3}, second = {4, 5, 6, 7};
  for (const auto& [snapshot_tick, bytes] : {std::pair{std::int64_t{1}, first}, {std::int64_t{3}, second}}) {
    writer.append(s_tick, snapshot_tick);
    writer.append(s_offset, writer.row_count(blob));
    writer.append(s_size, std::uint64_t{bytes.size()});
    writer.append(s_hash, std::uint64_t{2000} + snapshot_tick);
    writer.append_rows(blob, std::span<const std::uint8_t>(bytes));
  }
  writer.finish({schema::Outcome::trachea, 0.05, 0.04});
}

class TrialLogReaderTest : public ::testing::Test {
 protected:
  void SetUp() override { write_full_log(path_); }
  // Replaces `dataset` with `values` of `shape` (a corrupt copy of the log).
  template <class T>
  void replace(const std::string& dataset, const std::vector<T>& values, const std::vector<hsize_t>& shape) {
    h5::Handle file(H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    ASSERT_TRUE(file.valid());
    ASSERT_GE(H5Ldelete(file.get(), dataset.c_str(), H5P_DEFAULT), 0) << dataset;
    h5::write_dataset(file.get(), dataset, values, shape, "1");
  }
  void set_attribute(const std::string& group, const std::string& name, const std::string& value) {
    h5::Handle file(H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    h5::Handle object = h5::open_group(file.get(), group);
    H5Adelete(object.get(), name.c_str());
    h5::write_attribute(object.get(), name, value);
  }
  // The one-line error `read` throws on the log (it must name the file).
  std::string error_of(const std::function<void(const schema::TrialLogReader&)>& read) {
    h5::forget_checked_files();
    try {
      const schema::TrialLogReader log(path_);
      read(log);
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind(path_.string() + ": ", 0), 0u) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
      return message;
    }
    ADD_FAILURE() << "no error";
    return "";
  }
  test::TempDir dir_;
  std::filesystem::path path_ = dir_ / "trial.h5";
};

TEST_F(TrialLogReaderTest, MetaSceneFramesAndControlsReadAsWritten) {
  const schema::TrialLogReader log(path_);
  EXPECT_TRUE(log.complete());
  EXPECT_EQ(log.required_meta_text("trial_id"), "R1");
  EXPECT_EQ(log.meta_text("subject_id"), "S7");
  EXPECT_EQ(log.required_meta_number("dt_s"), 0.01);
  EXPECT_EQ(log.meta_integer("seed"), 3);
  EXPECT_FALSE(log.meta_text("no_such_attribute").has_value());
  EXPECT_EQ(log.scene_text(), R"({"name":"round trip"})");
  EXPECT_EQ(log.frame_rows(), 5u);
  EXPECT_EQ(log.frame_ticks(), (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(log.frame_times_s(), (std::vector<double>{0.01, 0.02, 0.03, 0.04, 0.05}));
  EXPECT_EQ(log.frame_state_hashes(), (std::vector<std::uint64_t>{1000, 1001, 1002, 1003, 1004}));
  EXPECT_EQ(log.control(schema::Control::jaw_angle_rad), (std::vector<double>{0.0, 0.2, 0.4, 0.2 * 3, 0.8}));
  EXPECT_EQ(log.control(schema::Control::table_angle_rad)->at(4), -0.1 * 4);
}

TEST_F(TrialLogReaderTest, ProbesReadByTheirTableIdInEachDtype) {
  const schema::TrialLogReader log(path_);
  const auto tip = log.probe<double>(Probe::ett_tip_position_m);
  ASSERT_TRUE(tip.has_value());
  EXPECT_EQ(tip->rows, 5u);
  EXPECT_EQ(tip->width, 3u);
  EXPECT_EQ(tip->values[3 * 4], 0.04);
  EXPECT_EQ(tip->values[3 * 4 + 2], 0.02);
  EXPECT_EQ(log.probe<std::uint8_t>(Probe::blade_in_mouth)->values, (std::vector<std::uint8_t>{0, 0, 1, 1, 1}));
  EXPECT_EQ(log.probe<double>(Probe::blade_in_mouth)->values, (std::vector<double>{0, 0, 1, 1, 1}));
  EXPECT_EQ(log.probe<std::int32_t>(Probe::sightline_label)->values, (std::vector<std::int32_t>{-1, -1, -1, 1, -1}));
  EXPECT_EQ(log.probe<double>(Probe::insertion_depth_m)->values.at(2), 0.004);
  EXPECT_FALSE(log.probe<double>(Probe::gum_force_N).has_value());
  EXPECT_EQ(log.probe_labels(), (std::vector<std::string>{"tongue", "epiglottis"}));
}

TEST_F(TrialLogReaderTest, InputsInstrumentsAndHapticRowsReadAsWritten) {
  const schema::TrialLogReader log(path_);
  ASSERT_EQ(log.sensor_ids(), (std::vector<std::string>{"scope"}));
  const schema::SensorRows scope = log.sensor("scope");
  EXPECT_EQ(scope.kind, "em_tracker");
  EXPECT_EQ(scope.rate_hz, 120.0);
  EXPECT_EQ(scope.activation_names, (std::vector<std::string>{"trigger", "hinge"}));
  EXPECT_EQ(scope.sim_tick, (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(scope.device_time_s.at(1), 0.02 - 0.001);
  EXPECT_EQ(scope.position_m.values.at(3 * 2), 0.2);
  EXPECT_EQ(scope.orientation_wxyz.width, 4u);
  EXPECT_EQ(scope.activation.width, 2u);
  EXPECT_EQ(scope.activation.values, (std::vector<double>{0, 0.5, 1, 0.5, 0, 0.5, 1, 0.5, 0, 0.5}));
  ASSERT_TRUE(scope.world_from_device.has_value());
  EXPECT_EQ(scope.world_from_device->at(15), 4.0);
  ASSERT_EQ(log.instrument_names(), (std::vector<std::string>{"laryngoscope"}));
  const schema::InstrumentRows scope_pose = log.instrument("laryngoscope");
  EXPECT_EQ(scope_pose.kinematic_position_m.values.at(3 * 4), 4.0);
  EXPECT_EQ(scope_pose.kinematic_orientation_wxyz.values.at(1), 1.0);
  ASSERT_TRUE(scope_pose.proxy_position_m.has_value());
  EXPECT_EQ(scope_pose.proxy_position_m->values.at(3 * 2), 3.0);
  EXPECT_EQ(scope_pose.proxy_orientation_wxyz->values.at(2), 1.0);
  const auto haptic = log.haptic();
  ASSERT_TRUE(haptic.has_value());
  EXPECT_EQ(haptic->time_s.size(), 5u);
  EXPECT_EQ(haptic->force_N.values.at(3 * 4), 2.0);
  EXPECT_FALSE(haptic->force_rigid_N.has_value());
}

TEST_F(TrialLogReaderTest, EventsSnapshotsAndOutcomeReadAsWritten) {
  const schema::TrialLogReader log(path_);
  const std::vector<schema::LoggedEvent> events = log.events();
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[1].kind, schema::EventKind::blade_insertion);
  EXPECT_EQ(events[1].tick, 2);
  EXPECT_EQ(events[2].kind, schema::EventKind::outcome);
  EXPECT_EQ(events[2].value, 1.0);
  const schema::SnapshotIndex index = log.snapshot_index();
  EXPECT_EQ(index.format, "test-state-1");
  EXPECT_EQ(index.ticks, (std::vector<std::int64_t>{1, 3}));
  EXPECT_EQ(index.offsets_bytes, (std::vector<std::uint64_t>{0, 3}));
  EXPECT_EQ(index.state_hashes, (std::vector<std::uint64_t>{2001, 2003}));
  EXPECT_EQ(index.blob_bytes, 7u);
  EXPECT_EQ(log.snapshot_bytes(index, 1), (std::vector<std::uint8_t>{4, 5, 6, 7}));
  EXPECT_EQ(log.snapshot_bytes(index, 0), (std::vector<std::uint8_t>{1, 2, 3}));
  EXPECT_EQ(schema::latest_snapshot_at_or_before(index, 2), 0u);
  EXPECT_EQ(schema::latest_snapshot_at_or_before(index, 9), 1u);
  EXPECT_FALSE(schema::latest_snapshot_at_or_before(index, 0).has_value());
  const auto outcome = log.outcome();
  ASSERT_TRUE(outcome.has_value());
  EXPECT_EQ(outcome->result, schema::Outcome::trachea);
  EXPECT_EQ(outcome->end_time_s, 0.05);
  EXPECT_EQ(outcome->placement_time_s, 0.04);
  EXPECT_FALSE(outcome->recovered);
}

TEST_F(TrialLogReaderTest, ACorruptMetaOrSceneIsOneLineNamingTheFile) {
  set_attribute("meta", "dt_s", "fast");
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) { log.required_meta_number("dt_s"); }).find("dt_s"),
            std::string::npos);
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.required_meta_text("no_such");
            }).find("meta has no attribute 'no_such'"),
            std::string::npos);
  replace<double>("scene/text", {1.0}, {1});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) { log.scene_text(); }).find("scene/text"),
            std::string::npos);
}

TEST_F(TrialLogReaderTest, AFrameColumnOfTheWrongRankIsRefused) {
  replace<double>("frames/time_s", std::vector<double>(10, 0.0), {5, 2});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.frame_times_s();
            }).find("frames/time_s has 2 dimensions, not 1"),
            std::string::npos);
  replace<double>("frames/controls/head_angle_rad", std::vector<double>(10, 0.0), {5, 2});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.control(schema::Control::head_angle_rad);
            }).find("head_angle_rad"),
            std::string::npos);
}

TEST_F(TrialLogReaderTest, AProbeOfAnotherWidthThanTheTableIsRefused) {
  replace<double>("probes/ett_tip_position_m", std::vector<double>(10, 0.0), {5, 2});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.probe<double>(Probe::ett_tip_position_m);
            }).find("probes/ett_tip_position_m has rows of 2 values, not 3"),
            std::string::npos);
}

TEST_F(TrialLogReaderTest, AnUndeclaredEventKindOrRaggedEventsAreRefused) {
  replace<std::int32_t>("events/kind", {0, 99, 14}, {3});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) { log.events(); }).find("events/kind 99 at event 1"),
            std::string::npos);
  replace<std::int32_t>("events/kind", {0, 1}, {2});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) { log.events(); }).find("differ in length"),
            std::string::npos);
}

TEST_F(TrialLogReaderTest, ASensorOrInstrumentOfTheWrongWidthIsRefused) {
  replace<double>("inputs/scope/position_m", std::vector<double>(20, 0.0), {5, 4});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.sensor("scope");
            }).find("inputs/scope/position_m has rows of 4"),
            std::string::npos);
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) { log.sensor("../frames"); }).find("no member name"),
            std::string::npos);
  replace<double>("frames/instruments/laryngoscope/proxy_orientation_wxyz", std::vector<double>(15, 0.0), {5, 3});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.instrument("laryngoscope");
            }).find("proxy_orientation_wxyz"),
            std::string::npos);
  replace<double>("haptic/force_N", std::vector<double>(5, 0.0), {5});
  EXPECT_NE(
      error_of([](const schema::TrialLogReader& log) { log.haptic(); }).find("haptic/force_N has 1 dimensions, not 2"),
      std::string::npos);
}

TEST_F(TrialLogReaderTest, ASnapshotIndexThatDisagreesOrPointsPastTheBlobIsRefused) {
  replace<std::uint64_t>("snapshots/size_bytes", {3, 400}, {2});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.snapshot_bytes(log.snapshot_index(), 1);
            }).find("snapshot 1 lies outside snapshots/blob"),
            std::string::npos);
  replace<std::uint64_t>("snapshots/size_bytes", {3}, {1});
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) { log.snapshot_index(); }).find("differ in length"),
            std::string::npos);
}

TEST_F(TrialLogReaderTest, AnUndeclaredOutcomeIsRefused) {
  set_attribute("outcome", "result", "lungs");
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) { log.outcome(); }).find("outcome/result 'lungs'"),
            std::string::npos);
}

TEST_F(TrialLogReaderTest, AColumnDeclaringMoreRowsThanTheFileHoldsIsRefusedBeforeItIsRead) {
  {
    h5::Handle file(H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    h5::Handle dataset = h5::open_dataset(file.get(), "frames/time_s");
    const hsize_t rows[1] = {hsize_t{1} << 40};
    ASSERT_GE(H5Dset_extent(dataset.get(), rows), 0);
  }
  EXPECT_NE(error_of([](const schema::TrialLogReader& log) {
              log.frame_times_s();
            }).find("dataset 'frames/time_s' declares 8796093022208 bytes"),
            std::string::npos);
}

TEST_F(TrialLogReaderTest, AFileThatIsNoTrialLogIsRefusedWhenOpened) {
  std::ofstream(path_, std::ios::trunc) << "not hdf5 at all";
  EXPECT_FALSE(error_of([](const schema::TrialLogReader&) {}).empty());
}
}  // namespace
}  // namespace eti
