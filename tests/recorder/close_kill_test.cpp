// A kill while the writer closes a log (after the streaming file is closed, while the outcome is written into its
// copy) leaves the .partial whole, and `recover_log` closes it with the outcome the recording logged, not
// 'aborted'.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "eti/common/h5.hpp"
#include "eti/recorder/log_tools.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/schema/trial_log_writer.hpp"
#include "trial_log_fixture.hpp"
#include "writer_meta.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
constexpr int kFrames = 20'000;

// Streams a trial of kFrames frames with a placement and a trachea outcome event, then closes it.
[[noreturn]] void record_and_close(const fs::path& final_path) {
  try {
    schema::TrialLogWriter writer(final_path, test::writer_meta("C1", "S1", 0.01), "{}");
    const auto tick = writer.declare("frames/tick");
    const auto time = writer.declare("frames/time_s");
    const auto hash = writer.declare("frames/state_hash");
    const auto event_time = writer.declare("events/time_s");
    const auto event_tick = writer.declare("events/tick");
    const auto event_kind = writer.declare("events/kind");
    const auto event_value = writer.declare("events/value");
    writer.add_group("snapshots", {{"format", std::string("test")}});
    const auto snapshot_tick = writer.declare("snapshots/tick");
    const auto snapshot_offset = writer.declare("snapshots/offset_bytes");
    const auto snapshot_size = writer.declare("snapshots/size_bytes");
    const auto snapshot_hash = writer.declare("snapshots/state_hash");
    const auto blob = writer.declare("snapshots/blob");
    writer.start();
    auto event = [&](std::int64_t at, std::int32_t kind, double value) {
      writer.append(event_time, (at + 1) * 0.01);
      writer.append(event_tick, at);
      writer.append(event_kind, kind);
      writer.append(event_value, value);
    };
    const std::vector<std::uint8_t> bytes(2048, 7);  // enough data that the close's copy takes a while
    for (std::int64_t i = 0; i < kFrames; ++i) {
      writer.append(tick, i);
      writer.append(time, (i + 1) * 0.01);
      writer.append(hash, static_cast<std::uint64_t>(i));
      writer.append(snapshot_tick, i);
      writer.append(snapshot_offset, static_cast<std::uint64_t>(i) * bytes.size());
      writer.append(snapshot_size, static_cast<std::uint64_t>(bytes.size()));
      writer.append(snapshot_hash, static_cast<std::uint64_t>(i));
      writer.append_rows(blob, std::span<const std::uint8_t>(bytes));
      if (i == 5000) event(i, 13, 0.0);  // ett_placed
      if (i % 1000 == 999) writer.flush();
    }
    event(kFrames - 1, 14, 1.0);  // outcome: trachea
    event(kFrames - 1, 1, 0.0);   // trial_end
    writer.finish({schema::Outcome::trachea, kFrames * 0.01, 5001 * 0.01});
    _exit(0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "child: %s\n", e.what());
    _exit(2);
  }
}

bool close_has_begun(const fs::path& directory) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(directory, ec))
    if (entry.path().filename().string().starts_with(".trial.h5.tmp-")) return true;
  return false;
}

TEST(CloseKill, AKillInsideTheCloseLeavesTheRecordingWholeWithItsOutcome) {
  test::TempDir dir;
  const fs::path final_path = dir / "trial.h5";
  const pid_t child = fork();
  if (child == 0) record_and_close(final_path);
  bool begun = false;
  for (auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
       !begun && std::chrono::steady_clock::now() < until;)
    begun = close_has_begun(dir.path());
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(begun) << "the close never began";
  ASSERT_TRUE(WIFSIGNALED(status)) << "the close finished before the kill; the test did not test it";
  ASSERT_FALSE(fs::exists(final_path)) << "a half-written log took the final name";
  const fs::path partial = schema::partial_path_for(final_path);
  const auto report = schema::validate_trial_log(partial);
  for (const auto& issue : report.issues)
    EXPECT_NE(issue.severity, schema::ValidationIssue::Severity::error) << issue.message;
  EXPECT_EQ(report.frame_count, kFrames) << "the .partial holds every frame";

  schema::recover_trial_log(partial, final_path, false);
  h5::Handle log = h5::open_file_read(final_path);
  h5::Handle outcome = h5::open_group(log.get(), "outcome");
  EXPECT_EQ(h5::read_string_attribute(outcome.get(), "result"), "trachea");
  EXPECT_DOUBLE_EQ(h5::read_double_attribute(outcome.get(), "end_time_s"), kFrames * 0.01);
  EXPECT_DOUBLE_EQ(h5::read_double_attribute(outcome.get(), "placement_time_s"), 5001 * 0.01);
  EXPECT_EQ(h5::read_int_attribute(outcome.get(), "recovered"), 1);
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
// A writer killed while it had the file open outside SWMR streaming leaves the superblock's "open for writing"
// mark, which the library refuses; recover reads a copy with the mark cleared and leaves the file as it was.
TEST(CloseKill, RecoverReadsAFileStillMarkedOpenForWriting) {
  test::TempDir dir;
  const fs::path partial = dir / "trial.h5.partial";
  fs::copy_file(fs::path(ETI_SOURCE_DIR) / "tests/data/hostile-logs/sound.h5", partial);
  {
    h5::Handle file = h5::open_file_write(partial);
    ASSERT_GE(H5Ldelete(file.get(), "outcome", H5P_DEFAULT), 0);
  }
  const pid_t child = fork();
  if (child == 0) {
    h5::Handle file = h5::open_file_write(partial);  // marks the superblock
    kill(getpid(), SIGKILL);
    _exit(2);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  ASSERT_TRUE(h5::marked_open_for_writing(partial));
  std::ifstream in(partial, std::ios::binary);
  const std::string before((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_FALSE(schema::validate_trial_log(partial).ok()) << "the library opens a marked file: nothing to test";

  const fs::path output = dir / "trial.h5";
  schema::recover_trial_log(partial, output, false);
  const auto report = schema::validate_trial_log(output);
  EXPECT_TRUE(report.ok());
  EXPECT_EQ(report.frame_count, 30);
  std::ifstream again(partial, std::ios::binary);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(again)), std::istreambuf_iterator<char>()), before)
      << "the recording was modified";
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 2U) << "the unmarked copy is removed";
}
}  // namespace
}  // namespace eti
