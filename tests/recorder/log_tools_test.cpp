// eti log info / recover on real files: a summary with the right numbers, and a killed recording turned into a
// valid aborted log (also in the HDF5 1.8 format, read back by h5py), the input untouched.
#include "eti/recorder/log_tools.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/recorder/example_log.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/schema/trial_log_writer.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"
#include "writer_meta.hpp"

namespace eti {
namespace {
// A recording of 300 frames flushed, then 5 unflushed frames, then SIGKILL: a .partial with 300 complete frames.
std::filesystem::path killed_recording(const std::filesystem::path& final_path) {
  const pid_t child = fork();
  if (child == 0) {
    try {
      const schema::Attributes meta = test::writer_meta("K1", "S9", 0.01);
      schema::TrialLogWriter writer(final_path, meta, "{}");
      const auto tick = writer.declare("frames/tick");
      const auto time = writer.declare("frames/time_s");
      const auto hash = writer.declare("frames/state_hash");
      const auto depth = writer.declare("probes/insertion_depth_m");
      const auto event_time = writer.declare("events/time_s");
      const auto event_tick = writer.declare("events/tick");
      const auto event_kind = writer.declare("events/kind");
      const auto event_value = writer.declare("events/value");
      writer.start();
      writer.append(event_time, 0.0);
      writer.append(event_tick, std::int64_t{0});
      writer.append(event_kind, std::int32_t{0});
      writer.append(event_value, 0.0);
      for (int i = 0; i < 305; ++i) {
        writer.append(tick, std::int64_t{i});
        writer.append(time, (i + 1) * 0.01);
        writer.append(hash, std::uint64_t{7} * static_cast<std::uint64_t>(i));
        writer.append(depth, 0.0001 * i);
        if (i == 299) writer.flush();
      }
      kill(getpid(), SIGKILL);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
    }
    _exit(2);
  }
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status)) << "the recording child failed before the kill";
  return schema::partial_path_for(final_path);
}

TEST(LogTools, SummaryOfExampleLog) {
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  recorder::ExampleTrial trial;
  trial.scene_text = std::string(schema::builtin_scene_text("term-default"));
  trial.duration_s = 20.0;
  recorder::write_example_log(path, trial);
  const auto summary = recorder::summarize_log(path);
  EXPECT_EQ(summary.frame_count, 1200);
  EXPECT_NEAR(summary.duration_s, 20.0, 1e-9);
  EXPECT_EQ(summary.outcome, "trachea");
  EXPECT_EQ(summary.scene_name, "term-default");
  const std::string text = recorder::format_summary(summary);
  EXPECT_NE(text.find("duration   20.00 s  (1200 frames at 16.67 ms)"), std::string::npos) << text;
  EXPECT_NE(text.find("probes (14): blade_in_mouth"), std::string::npos) << text;
}

TEST(LogTools, RecoverKilledRecording) {
  test::TempDir dir;
  const auto partial = killed_recording(dir / "trial.h5");
  ASSERT_TRUE(std::filesystem::exists(partial));
  const auto before = std::filesystem::file_size(partial);
  EXPECT_THROW(recorder::summarize_log(dir / "missing.h5"), Error);

  const auto recovered = dir / "trial.h5";
  schema::recover_trial_log(partial, recovered, false);
  EXPECT_EQ(std::filesystem::file_size(partial), before) << "the input is never modified";
  const auto report = schema::validate_trial_log(recovered);
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report.issues.empty()) << report.issues.at(0).message;
  EXPECT_EQ(report.frame_count, 300);
  const auto summary = recorder::summarize_log(recovered);
  EXPECT_EQ(summary.outcome, "aborted (recovered)");
  EXPECT_EQ(summary.trial_id, "K1");
  h5::Handle file = h5::open_file_read(recovered);
  h5::Handle outcome = h5::open_group(file.get(), "outcome");
  EXPECT_DOUBLE_EQ(h5::read_double_attribute(outcome.get(), "end_time_s"), 3.0);
  EXPECT_EQ(h5::read_dataset<double>(file.get(), "probes/insertion_depth_m").size(), 300u);

  EXPECT_THROW(schema::recover_trial_log(recovered, dir / "again.h5", false), Error) << "finished logs are refused";
  EXPECT_FALSE(std::filesystem::exists(dir / "again.h5"));
}

TEST(LogTools, RecoverInHdf5_1_8FormatReadableByH5py) {
  if (test::run_command("/usr/bin/python3 -c 'import h5py'").exit_status != 0) GTEST_SKIP() << "no h5py";
  test::TempDir dir;
  const auto partial = killed_recording(dir / "trial.h5");
  const auto old_format = dir / "trial-v18.h5";
  schema::recover_trial_log(partial, old_format, true);
  ASSERT_TRUE(schema::validate_trial_log(old_format).ok());
  std::ofstream(dir / "read.py") << "import h5py,sys\n"
                                    "f=h5py.File(sys.argv[1],'r')\n"
                                    "print(f['frames/tick'].shape[0], f['frames/tick'].attrs['units'],"
                                    " f['outcome'].attrs['result'], f['meta'].attrs['subject_id'])\n";
  const auto result = test::run_command("/usr/bin/python3 " + test::shell_quote((dir / "read.py").string()) + " " +
                                        test::shell_quote(old_format.string()));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_EQ(result.stdout_text, "300 tick aborted S9\n");
}
}  // namespace
}  // namespace eti
