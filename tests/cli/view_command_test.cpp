// eti view and eti rate from the command line: the rating scale is the scoring model's (the shipped 3-point model
// unless --model names another), a --scale that disagrees is refused before the viewer opens (exit 1, one line), and
// a --keys / --script burst acts in full; without a display the window commands refuse with what to do instead.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "eti/common/atomic_file.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using test::run_command;
using test::shell_quote;

// The viewer draws with Mesa and writes its text through cairo and fontconfig, whose caches LeakSanitizer reports
// (the GL tests run without leak checks for the same reason); every other sanitizer check stays on.
std::string eti_command(const std::string& arguments) {
  return "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 " + shell_quote(ETI_EXECUTABLE) + " " + arguments;
}

// The rows of a ratings CSV (data-schema/ratings-v1.md) as (score, scale): the third and fourth fields.
std::vector<std::pair<int, int>> scores(const fs::path& csv) {
  std::vector<std::pair<int, int>> out;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    const size_t a = line.find(','), b = line.find(',', a + 1), c = line.find(',', b + 1), d = line.find(',', c + 1);
    out.push_back({std::stoi(line.substr(b + 1, c - b - 1)), std::stoi(line.substr(c + 1, d - c - 1))});
  }
  return out;
}

size_t line_count(const std::string& text) {
  size_t lines = 0;
  for (char c : text) lines += c == '\n';
  return lines;
}

TEST(ViewCommand, TheRatingScaleIsTheModelsAndAMismatchIsRefused) {
  test::TempDir dir;
  fs::create_directories(dir / "cohort");
  const fs::path log = dir / "cohort" / "t.h5";
  test::MinimalLogOptions options;
  options.frame_count = 600;  // 10 s
  test::write_minimal_trial_log(log, options);
  const std::string view = "view " + shell_quote(log.string()) + " --from-log --size 160x164 --rater R1 -o " +
                           shell_quote((dir / "r.csv").string());
  // The shipped model is 3-point: 5 is no rating, 3 is; seven seeks in one burst land at 7 s.
  auto result = run_command(eti_command(view + " --keys '5{]]]]]]]}3q'"));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_NE(result.stdout_text.find("t = 7.0000 s"), std::string::npos) << result.stdout_text;
  EXPECT_EQ(scores(dir / "r.csv"), (std::vector<std::pair<int, int>>{{3, 3}}));
  // A 5-point --scale disagrees with it: refused, one line, nothing written.
  result = run_command(eti_command(view + " --scale 5 --keys 5q"));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_EQ(line_count(result.stderr_text), 1u) << result.stderr_text;
  EXPECT_NE(result.stderr_text.find("--scale 5 disagrees with the 3-point scale"), std::string::npos)
      << result.stderr_text;
  result =
      run_command(eti_command("rate --cohort " + shell_quote((dir / "cohort").string()) +
                              " --rater R2 --from-log --scale 4 --keys q -o " + shell_quote((dir / "r.csv").string())));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_NE(result.stderr_text.find("rate: --scale 4 disagrees with the 3-point scale"), std::string::npos)
      << result.stderr_text;
  EXPECT_EQ(scores(dir / "r.csv").size(), 1u);
  // A 5-point model: its scale is the rating scale, and --scale 5 agrees with it.
  std::string model = read_text_file(fs::path(ETI_SOURCE_DIR) / "models" / "seed-table-6.2.json");
  const size_t at = model.find("\"scale\": 3");
  ASSERT_NE(at, std::string::npos);
  model.replace(at, 10, "\"scale\": 5");
  write_text_atomically(dir / "five.json", model);
  result = run_command(eti_command(view + " --model " + shell_quote((dir / "five.json").string()) + " --keys 5q"));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  result =
      run_command(eti_command(view + " --model " + shell_quote((dir / "five.json").string()) + " --scale 5 --keys 4q"));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_EQ(scores(dir / "r.csv"), (std::vector<std::pair<int, int>>{{3, 3}, {5, 5}, {4, 5}}));
  // A script with a malformed directive: one line naming the file.
  std::ofstream(dir / "bad.txt") << "]]@jump 3;";
  result = run_command(eti_command(view + " --script " + shell_quote((dir / "bad.txt").string())));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_NE(result.stderr_text.find("bad.txt: unknown directive '@jump 3;'"), std::string::npos) << result.stderr_text;
}
// Without a display the window commands say what to do instead, exit 1 and write nothing (HighGUI's Qt would abort
// the process).
TEST(ViewCommand, WindowCommandsWithoutADisplayNameTheAlternatives) {
  test::TempDir dir;
  const fs::path log = dir / "t.h5";
  test::write_minimal_trial_log(log, {});
  const std::string no_display = "env -u DISPLAY -u QT_QPA_PLATFORM ";
  const auto view = run_command(no_display + eti_command("view " + shell_quote(log.string())));
  EXPECT_EQ(view.exit_status, 1) << view.stderr_text;
  EXPECT_NE(view.stderr_text.find(
                "eti view needs a display (DISPLAY is not set); --keys or --script runs it without a window"),
            std::string::npos)
      << view.stderr_text;
  const fs::path recorded = dir / "live.h5";
  const auto record = run_command(
      no_display + eti_command("record --scene term-coarse --input interactive -o " + shell_quote(recorded.string())));
  EXPECT_EQ(record.exit_status, 1) << record.stderr_text;
  EXPECT_NE(
      record.stderr_text.find("needs a display (DISPLAY is not set); without one, record with --input synthetic:"),
      std::string::npos)
      << record.stderr_text;
  EXPECT_FALSE(fs::exists(recorded) || fs::exists(recorded.string() + ".partial"));
  const auto rate = run_command("env -u QT_QPA_PLATFORM DISPLAY=:54323 " +
                                eti_command("rate --cohort " + shell_quote(dir.path().string()) + " --rater R1"));
  EXPECT_EQ(rate.exit_status, 1) << rate.stderr_text;
  EXPECT_NE(rate.stderr_text.find("no X server answers on DISPLAY :54323"), std::string::npos) << rate.stderr_text;
}

}  // namespace
}  // namespace eti
