// The streaming trial-log writer: a finished log validates; misuse is an error; and a writer killed with
// SIGKILL at random moments leaves a readable log holding every frame flushed before the kill.
#include "eti/schema/trial_log_writer.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <random>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_fixture.hpp"
#include "writer_meta.hpp"

namespace eti {
namespace {
using schema::Attributes;
using schema::TrialLogWriter;

Attributes test_meta() { return test::writer_meta("T1", "S1", 1.0 / 60.0); }

// Declares frames + one probe + events, streams `frame_count` frames (flushing each `flush_every`), and reports
// each flushed frame count through `on_flush`.
struct FrameStreamer {
  explicit FrameStreamer(TrialLogWriter& writer)
      : writer(writer),
        tick(writer.declare("frames/tick")),
        time(writer.declare("frames/time_s")),
        hash(writer.declare("frames/state_hash")),
        depth(writer.declare("probes/insertion_depth_m")),
        event_time(writer.declare("events/time_s")),
        event_tick(writer.declare("events/tick")),
        event_kind(writer.declare("events/kind")),
        event_value(writer.declare("events/value")) {
    writer.start();
  }

  template <class OnFlush>
  void stream(int frame_count, int flush_every, OnFlush on_flush) {
    for (int i = 0; i < frame_count; ++i) {
      writer.append(tick, std::int64_t{i});
      writer.append(time, (i + 1) / 60.0);
      writer.append(hash, static_cast<std::uint64_t>(i * 0x9e3779b97f4a7c15ULL));
      writer.append(depth, 0.001 * i);
      if (i % 50 == 0) {
        writer.append(event_time, (i + 1) / 60.0);
        writer.append(event_tick, std::int64_t{i});
        writer.append(event_kind, std::int32_t{i == 0 ? 0 : 8});
        writer.append(event_value, 0.0);
      }
      if ((i + 1) % flush_every == 0) {
        writer.flush();
        on_flush(i + 1);
      }
    }
  }

  TrialLogWriter& writer;
  schema::ColumnId tick, time, hash, depth, event_time, event_tick, event_kind, event_value;
};

TEST(TrialLogWriter, FinishedLogValidatesWithEveryRow) {
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  {
    TrialLogWriter writer(path, test_meta(), R"({"name":"test"})");
    writer.add_group("inputs/scope_tracker", {{"kind", std::string("em_tracker")}, {"rate_hz", 120.0}});
    const auto device_time = writer.declare("inputs/scope_tracker/device_time_s");
    const auto receive_time = writer.declare("inputs/scope_tracker/receive_time_s");
    const auto sim_tick = writer.declare("inputs/scope_tracker/sim_tick");
    const auto position = writer.declare("inputs/scope_tracker/position_m");
    const auto orientation = writer.declare("inputs/scope_tracker/orientation_wxyz");
    const auto activation = writer.declare("inputs/scope_tracker/activation", 2);
    FrameStreamer streamer(writer);
    for (int i = 0; i < 400; ++i) {
      writer.append(device_time, 5.0 + i / 120.0);
      writer.append(receive_time, i / 120.0);
      writer.append(sim_tick, std::int64_t{i / 2});
      const std::array<double, 3> p = {0.01 * i, 0, 0};
      writer.append(position, std::span<const double>(p));
      const std::array<double, 4> q = {1, 0, 0, 0};
      writer.append(orientation, std::span<const double>(q));
      const std::array<double, 2> buttons = {double(i % 2), 0.5};
      writer.append(activation, std::span<const double>(buttons));
    }
    streamer.stream(200, 7, [](int) {});
    EXPECT_EQ(writer.row_count(streamer.tick), 200u);
    EXPECT_FALSE(std::filesystem::exists(path));
    EXPECT_EQ(writer.finish({schema::Outcome::trachea, 200 / 60.0, 3.0}), path);
  }
  EXPECT_FALSE(std::filesystem::exists(schema::partial_path_for(path)));
  const auto report = schema::validate_trial_log(path);
  EXPECT_TRUE(report.ok()) << report.issues.at(0).message;
  EXPECT_TRUE(report.issues.empty());
  EXPECT_EQ(report.frame_count, 200);
  h5::Handle file = h5::open_file_read(path);
  std::vector<hsize_t> shape;
  const auto activation = h5::read_dataset<double>(file.get(), "inputs/scope_tracker/activation", &shape);
  EXPECT_EQ(shape, (std::vector<hsize_t>{400, 2}));
  EXPECT_EQ(activation[2 * 399], 1.0);
  EXPECT_EQ(h5::read_dataset<double>(file.get(), "probes/insertion_depth_m")[199], 0.001 * 199);
  h5::Handle outcome = h5::open_group(file.get(), "outcome");
  EXPECT_EQ(h5::read_string_attribute(outcome.get(), "result"), "trachea");
  EXPECT_EQ(h5::read_double_attribute(outcome.get(), "placement_time_s"), 3.0);
}

// The filters of a dataset's pipeline, in order.
std::vector<H5Z_filter_t> filters_of(hid_t file, const char* path) {
  h5::Handle dataset = h5::open_dataset(file, path);
  h5::Handle create(H5Dget_create_plist(dataset.get()), H5Pclose);
  std::vector<H5Z_filter_t> filters;
  for (int i = 0; i < H5Pget_nfilters(create.get()); ++i) {
    unsigned flags = 0;
    size_t values = 0;
    unsigned config = 0;
    filters.push_back(
        H5Pget_filter2(create.get(), static_cast<unsigned>(i), &flags, &values, nullptr, 0, nullptr, &config));
  }
  return filters;
}

hsize_t chunk_bytes_of(hid_t file, const char* path) {
  h5::Handle dataset = h5::open_dataset(file, path);
  h5::Handle create(H5Dget_create_plist(dataset.get()), H5Pclose);
  h5::Handle type(H5Dget_type(dataset.get()), H5Tclose);
  std::array<hsize_t, 4> chunk{};
  const int rank = H5Pget_chunk(create.get(), static_cast<int>(chunk.size()), chunk.data());
  hsize_t bytes = H5Tget_size(type.get());
  for (int axis = 0; axis < rank; ++axis) bytes *= chunk[static_cast<size_t>(axis)];
  return bytes;
}

TEST(TrialLogWriter, StreamsShuffledDeflatedChunksOfTensOfKiB) {
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  // Snapshot-like bytes: positions beside velocities and multipliers that are zero at rest.
  std::vector<std::uint8_t> bytes;
  for (int i = 0; i < 40'000; ++i) {
    const double value = i % 2 == 0 ? 0.01 * std::sin(0.001 * i) + 1e-9 * (i % 7) : 0.0;
    const auto* b = reinterpret_cast<const std::uint8_t*>(&value);
    bytes.insert(bytes.end(), b, b + sizeof value);
  }
  {
    TrialLogWriter writer(path, test_meta(), R"({"name":"test"})");
    writer.add_group("snapshots", {{"format", std::string("test")}});
    const auto blob = writer.declare("snapshots/blob");
    FrameStreamer streamer(writer);
    writer.append_rows(blob, std::span<const std::uint8_t>(bytes));
    streamer.stream(600, 30, [](int) {});
    writer.finish({schema::Outcome::none, 10.0, std::nullopt});
  }
  h5::Handle file = h5::open_file_read(path);
  using Filters = std::vector<H5Z_filter_t>;
  EXPECT_EQ(filters_of(file.get(), "frames/time_s"), (Filters{H5Z_FILTER_SHUFFLE, H5Z_FILTER_DEFLATE}));
  EXPECT_EQ(filters_of(file.get(), "events/kind"), (Filters{H5Z_FILTER_SHUFFLE, H5Z_FILTER_DEFLATE}));
  EXPECT_EQ(filters_of(file.get(), "snapshots/blob"), (Filters{H5Z_FILTER_DEFLATE})) << "shuffle is a no-op on u8";
  EXPECT_EQ(filters_of(file.get(), "scene/text"), Filters{}) << "written once, small";
  for (const char* dataset : {"frames/time_s", "events/kind", "snapshots/blob"}) {
    EXPECT_LE(chunk_bytes_of(file.get(), dataset), hsize_t{32} << 10) << dataset;
    EXPECT_GE(chunk_bytes_of(file.get(), dataset), hsize_t{16} << 10) << dataset;
  }
  EXPECT_EQ(h5::read_dataset<std::uint8_t>(file.get(), "snapshots/blob"), bytes);
  h5::Handle blob = h5::open_dataset(file.get(), "snapshots/blob");
  EXPECT_LT(H5Dget_storage_size(blob.get()), bytes.size() / 2) << "the zeros pack";
}

TEST(TrialLogWriter, MisuseIsAnError) {
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  TrialLogWriter writer(path, test_meta(), "{}");
  EXPECT_THROW(writer.declare("probes/no_such_probe"), Error);
  EXPECT_THROW(writer.declare("inputs/s/activation"), Error) << "open trailing dimension needs a width";
  EXPECT_THROW(writer.declare("scene/text"), Error) << "not appendable";
  const auto depth = writer.declare("probes/insertion_depth_m");
  const auto position = writer.declare("probes/ett_tip_position_m");
  writer.start();
  EXPECT_THROW(writer.declare("probes/gum_force_N"), Error) << "SWMR forbids new objects";
  EXPECT_THROW(writer.append(depth, std::int64_t{1}), Error) << "wrong dtype";
  const std::array<double, 2> short_row = {1, 2};
  EXPECT_THROW(writer.append(position, std::span<const double>(short_row)), Error) << "wrong row width";
  writer.append(depth, 0.5);
  EXPECT_EQ(writer.row_count(depth), 1u);
}

TEST(TrialLogWriter, NeverOverwritesAnExistingLog) {
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  test::write_minimal_trial_log(path);
  const auto size = std::filesystem::file_size(path);
  EXPECT_THROW(TrialLogWriter(path, test_meta(), "{}"), Error);
  EXPECT_EQ(std::filesystem::file_size(path), size);
  EXPECT_TRUE(schema::validate_trial_log(path).ok());
}

TEST(TrialLogWriter, SurvivesSigkillUpToTheLastFlush) {
  test::TempDir dir;
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> delay_ms(5, 120);
  constexpr int kKills = 20;
  for (int kill_index = 0; kill_index < kKills; ++kill_index) {
    const auto path = dir / ("killed-" + std::to_string(kill_index) + ".h5");
    int pipe_fds[2];
    ASSERT_EQ(pipe(pipe_fds), 0);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      close(pipe_fds[0]);
      try {
        TrialLogWriter writer(path, test_meta(), "{}");
        FrameStreamer streamer(writer);
        streamer.stream(1000000, 1, [&](int flushed) {
          if (write(pipe_fds[1], &flushed, sizeof flushed) != sizeof flushed) _exit(3);
        });
      } catch (...) {
        _exit(2);
      }
      _exit(0);
    }
    close(pipe_fds[1]);
    // Wait for the first flush, then let it run a random while and kill it mid-stream.
    int flushed = 0;
    ASSERT_EQ(read(pipe_fds[0], &flushed, sizeof flushed), static_cast<ssize_t>(sizeof flushed));
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    int value = 0;
    while (read(pipe_fds[0], &value, sizeof value) == static_cast<ssize_t>(sizeof value)) flushed = value;
    close(pipe_fds[0]);

    const auto partial = schema::partial_path_for(path);
    ASSERT_TRUE(std::filesystem::exists(partial));
    const auto report = schema::validate_trial_log(partial);
    ASSERT_TRUE(report.ok()) << "kill " << kill_index << ": " << report.issues.at(0).message;
    EXPECT_GE(report.frame_count, flushed) << "kill " << kill_index << " lost flushed frames";
    EXPECT_LE(report.frame_count, flushed + 1) << "at most the frame in flight beyond the last report";
    h5::Handle file = h5::open_file_read(partial);
    const auto ticks = h5::read_dataset<std::int64_t>(file.get(), "frames/tick");
    for (size_t i = 0; i < ticks.size(); ++i) ASSERT_EQ(ticks[i], static_cast<std::int64_t>(i));
  }
}
}  // namespace
}  // namespace eti
