// Values no trial can use are refused before anything is written: a usage error (status 2) naming the option, and
// no .partial left behind.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

TEST(RecordOptions, ImpossibleValuesAreUsageErrorsAndWriteNothing) {
  test::TempDir dir;
  const std::string output = shell_quote((dir / "trial.h5").string());
  struct Case {
    std::string arguments, names;
  };
  const std::string base = "record --scene capsule-pusher --input synthetic:push ";
  for (const Case& c :
       {Case{"--duration nan -o " + output, "--duration"}, Case{"--duration -5 -o " + output, "--duration"},
        Case{"--duration 1e300 -o " + output, "--duration"},
        Case{"--duration 1e-9 -o " + output, "shorter than one frame"}, Case{"--duration 1 -o ''", "-o,--output"},
        Case{"--seed 123456789012345678901 -o " + output, "--seed"}, Case{"--seed -3 -o " + output, "--seed"}}) {
    const auto result = run_command(eti_command(base + c.arguments));
    EXPECT_EQ(result.exit_status, 2) << c.arguments << "\n" << result.stderr_text;
    EXPECT_NE(result.stderr_text.find(c.names), std::string::npos) << c.arguments << "\n" << result.stderr_text;
    std::size_t files = 0;
    for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir.path())) ++files;
    EXPECT_EQ(files, 0U) << c.arguments << " left a file behind";
  }
}

TEST(RecordOptions, AStartTimeThatIsNotANumberIsAUsageError) {
  for (const std::string command : {"replay --verify x.h5 --from nan", "render x.h5 --from nan -o y"}) {
    const auto result = run_command(eti_command(command));
    EXPECT_EQ(result.exit_status, 2) << command << "\n" << result.stderr_text;
    EXPECT_NE(result.stderr_text.find("--from"), std::string::npos) << command << "\n" << result.stderr_text;
  }
}
}  // namespace
}  // namespace eti
