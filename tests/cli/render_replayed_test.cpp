// `eti render` re-simulates a recorded trial to draw its state (cli/replay_states.cpp): the same log and options
// give byte-identical frames, and they differ from the log-only drawing (`--from-log`: rest tissue, straight tube).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

// Mesa's llvmpipe keeps JIT-allocated memory whose stacks cannot be unwound, so under the sanitizers LeakSanitizer
// cannot tell it from ours (tests/CMakeLists.txt turns it off for the GL tests in tests/replay the same way).
std::string render_command(const std::string& arguments) {
  return "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 " + eti_command("render " + arguments);
}

std::string file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(RenderReplayed, SameLogSameFramesAndTheStateIsDrawn) {
  test::TempDir dir;
  const std::filesystem::path log = dir.path() / "trial.h5";
  const auto recorded = run_command(eti_command(
      "record --scene term-coarse --input synthetic:expert --duration 0.5 -o " + shell_quote(log.string())));
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text;
  const std::string options = " --view free --fps 10 --size 160x120 --overlays none -o ";
  for (const char* out : {"a/", "b/"}) {
    const auto rendered =
        run_command(render_command(shell_quote(log.string()) + options + shell_quote((dir.path() / out).string())));
    ASSERT_EQ(rendered.exit_status, 0) << rendered.stderr_text;
  }
  const auto from_log = run_command(render_command(shell_quote(log.string()) + " --from-log" + options +
                                                   shell_quote((dir.path() / "log/").string())));
  ASSERT_EQ(from_log.exit_status, 0) << from_log.stderr_text;
  int frames = 0, differ_from_log = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path() / "a")) {
    const std::string name = entry.path().filename().string();
    const std::string a = file_bytes(entry.path());
    ASSERT_FALSE(a.empty()) << name;
    EXPECT_EQ(a, file_bytes(dir.path() / "b" / name)) << name << ": two re-simulated renders differ";
    differ_from_log += a != file_bytes(dir.path() / "log" / name) ? 1 : 0;
    ++frames;
  }
  EXPECT_EQ(frames, 5);  // 0.5 s at 10 fps
  // Every frame draws the re-simulated tube and tissue, not the log-only rest anatomy.
  EXPECT_EQ(differ_from_log, frames);
}
// A render that starts late begins at the nearest snapshot (frame 119 here) and draws what a render that stepped
// there from the start draws, byte for byte.
TEST(RenderReplayed, ALateStartFromASnapshotDrawsTheSameFrames) {
  test::TempDir dir;
  const std::filesystem::path log = dir.path() / "trial.h5";
  const auto recorded = run_command(eti_command(
      "record --scene term-coarse --input synthetic:expert --seed 3 --duration 2.5 -o " + shell_quote(log.string())));
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text;
  const std::string options = " --view xsec --fps 10 --size 160x120 --overlays none -o ";
  const auto early = run_command(render_command(shell_quote(log.string()) + " --from 0.45 --to 2.25" + options +
                                                shell_quote((dir.path() / "early/").string())));
  ASSERT_EQ(early.exit_status, 0) << early.stderr_text;
  const auto late = run_command(render_command(shell_quote(log.string()) + " --from 2.05 --to 2.25" + options +
                                               shell_quote((dir.path() / "late/").string())));
  ASSERT_EQ(late.exit_status, 0) << late.stderr_text;
  for (int k = 0; k < 3; ++k) {
    const std::string late_frame = file_bytes(dir.path() / "late" / fmt::format("frame_{:06d}.png", k));
    ASSERT_FALSE(late_frame.empty()) << k;
    EXPECT_EQ(late_frame, file_bytes(dir.path() / "early" / fmt::format("frame_{:06d}.png", k + 16))) << k;
  }
}
}  // namespace
}  // namespace eti
