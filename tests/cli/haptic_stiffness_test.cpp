// The scene's per-tissue stiffness reaches the recorded haptic soft force (seed eq. 3.2, f_soft linear in mu) and the
// gum-force probe: the same trial recorded with every tissue's stiffness doubled logs exactly twice the soft force,
// tick for tick, and twice the gum force, frame for frame (the physics never depends on either, and doubling is
// exact in floating point); with only the gums' stiffness doubled, the soft force changes in the ticks that follow
// gum contacts and nowhere else.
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

std::vector<double> read_stream(const std::filesystem::path& log, const char* dataset) {
  h5::Handle file = h5::open_file_read(log);
  return h5::read_dataset<double>(file.get(), dataset);
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(HapticStiffness, TheScenesTissueStiffnessScalesTheSoftForceAndTheGumForce) {
  test::TempDir dir;
  const nlohmann::json scene =
      nlohmann::json::parse(read_text(std::filesystem::path(ETI_SOURCE_DIR) / "scenes/term-coarse.json"));
  nlohmann::json stiff = scene, stiff_gums = scene;
  for (const char* tissue : {"body", "tongue", "epiglottis", "gum"}) {
    auto& mu = stiff["haptics"]["tissue_stiffness_N_per_m"][tissue];
    mu = 2.0 * mu.get<double>();
  }
  auto& gum = stiff_gums["haptics"]["tissue_stiffness_N_per_m"]["gum"];
  gum = 2.0 * gum.get<double>();
  std::ofstream(dir.path() / "stiff.json") << stiff.dump(2);
  std::ofstream(dir.path() / "stiff-gums.json") << stiff_gums.dump(2);
  // A fast novice of one attempt, the preset itself: the blade enters the mouth at 3.2 s of trial and presses on the
  // gums from 5.6 s (43 frames of gum force, up to 7 N, by 6.5 s).
  std::ofstream(dir.path() / "novice.json")
      << R"({"preset": "novice", "speed": 5.0, "attempts": 1, "style_spread": 0})";
  const std::string common = " --input synthetic:" + shell_quote((dir.path() / "novice.json").string()) +
                             " --seed 3 --duration 6.5 --threads 1 -o ";
  const auto record = [&](const std::string& scene_argument, const char* log) {
    return eti_command("record --scene " + scene_argument + common + shell_quote((dir.path() / log).string()));
  };
  // The three recordings at once, as processes; the group fails if any does.
  const std::string all = "{ " + record("term-coarse", "plain.h5") + " & a=$!; " +
                          record(shell_quote((dir.path() / "stiff.json").string()), "stiff.h5") + " & b=$!; " +
                          record(shell_quote((dir.path() / "stiff-gums.json").string()), "stiff-gums.h5") +
                          " & c=$!; wait $a && wait $b && wait $c; }";
  const auto recorded = run_command(all);
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text;

  const std::vector<double> plain = read_stream(dir.path() / "plain.h5", "haptic/force_soft_N");
  const std::vector<double> doubled = read_stream(dir.path() / "stiff.h5", "haptic/force_soft_N");
  const std::vector<double> gums_doubled = read_stream(dir.path() / "stiff-gums.h5", "haptic/force_soft_N");
  ASSERT_EQ(plain.size(), doubled.size());
  ASSERT_EQ(plain.size(), gums_doubled.size());
  ASSERT_GE(plain.size(), 3u * 6500u);  // 1 kHz ticks
  double max_plain_N = 0.0;
  std::size_t loaded_ticks = 0, gum_changed_ticks = 0;
  for (std::size_t i = 0; i < plain.size(); ++i) {
    ASSERT_EQ(doubled[i], 2.0 * plain[i]) << "component " << i;
    max_plain_N = std::max(max_plain_N, std::abs(plain[i]));
    loaded_ticks += plain[i] != 0.0 ? 1 : 0;
    gum_changed_ticks += i % 3 == 0 && (gums_doubled[i] != plain[i] || gums_doubled[i + 1] != plain[i + 1] ||
                                        gums_doubled[i + 2] != plain[i + 2])
                             ? 1
                             : 0;
  }
  EXPECT_GT(max_plain_N, 0.01);  // the blade really loaded the tissue
  EXPECT_GT(loaded_ticks, 100u);

  const std::vector<double> plain_gum = read_stream(dir.path() / "plain.h5", "probes/gum_force_N");
  const std::vector<double> doubled_gum = read_stream(dir.path() / "stiff.h5", "probes/gum_force_N");
  ASSERT_EQ(plain_gum.size(), doubled_gum.size());
  std::size_t gum_frames = 0;
  for (std::size_t i = 0; i < plain_gum.size(); ++i) {
    ASSERT_EQ(doubled_gum[i], 2.0 * plain_gum[i]) << "frame " << i;
    gum_frames += plain_gum[i] > 0.0 ? 1 : 0;
  }
  EXPECT_GT(gum_frames, 30u);
  // The gums' stiffness is in the haptic force: some ticks change, and only as many as follow gum-contact frames
  // (a frame's snapshot serves the 1000/60 ticks until the next one).
  EXPECT_GT(gum_changed_ticks, 0u);
  EXPECT_LE(gum_changed_ticks, 17u * gum_frames);
}
}  // namespace
}  // namespace eti
