// The scene's per-tissue stiffness reaches the recorded haptic soft force (seed eq. 3.2, f_soft linear in mu): the
// same trial recorded with every tissue's stiffness doubled logs exactly twice the soft force, tick for tick (the
// physics never depends on the haptic stream, and doubling is exact in floating point).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "eti/common/h5.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(HapticStiffness, DoublingTheScenesTissueStiffnessDoublesTheSoftForce) {
  test::TempDir dir;
  nlohmann::json scene =
      nlohmann::json::parse(read_text(std::filesystem::path(ETI_SOURCE_DIR) / "scenes/term-coarse.json"));
  auto& mu = scene["haptics"]["tissue_stiffness_N_per_m"];
  for (const char* tissue : {"body", "tongue", "epiglottis"}) mu[tissue] = 2.0 * mu[tissue].get<double>();
  std::ofstream(dir.path() / "stiff.json") << scene.dump(2);
  // A fast expert: the blade first loads the tongue at 4.0 s of trial, so 4.3 s hold 0.3 s of soft contact.
  std::ofstream(dir.path() / "expert.json") << R"({"preset": "expert", "speed": 5.0})";
  const std::string common = " --input synthetic:" + shell_quote((dir.path() / "expert.json").string()) +
                             " --seed 3 --duration 4.3 --threads 1 -o ";
  // Both recordings at once, as two processes; the group fails if either does.
  const std::string both =
      "{ " + eti_command("record --scene term-coarse" + common + shell_quote((dir.path() / "plain.h5").string())) +
      " & plain=$!; " +
      eti_command("record --scene " + shell_quote((dir.path() / "stiff.json").string()) + common +
                  shell_quote((dir.path() / "stiff.h5").string())) +
      " & stiff=$!; wait $plain && wait $stiff; }";
  const auto recorded = run_command(both);
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text;

  const auto soft_force = [&](const char* name) {
    h5::Handle file = h5::open_file_read(dir.path() / name);
    return h5::read_dataset<double>(file.get(), "haptic/force_soft_N");
  };
  const std::vector<double> plain = soft_force("plain.h5");
  const std::vector<double> stiff = soft_force("stiff.h5");
  ASSERT_EQ(plain.size(), stiff.size());
  ASSERT_GE(plain.size(), 3u * 4000u);  // 1 kHz ticks
  double max_plain_N = 0.0;
  std::size_t loaded_ticks = 0;
  for (std::size_t i = 0; i < plain.size(); ++i) {
    ASSERT_EQ(stiff[i], 2.0 * plain[i]) << "component " << i;
    max_plain_N = std::max(max_plain_N, std::abs(plain[i]));
    loaded_ticks += plain[i] != 0.0 ? 1 : 0;
  }
  EXPECT_GT(max_plain_N, 0.01);  // the blade really loaded the tissue (0.5 N peak seen)
  EXPECT_GT(loaded_ticks, 100u);
}
}  // namespace
}  // namespace eti
