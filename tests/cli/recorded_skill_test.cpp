// The skill test through the real binary on term-coarse: a novice and an expert synthetic operator recorded on the
// simulated airway (the two runs in parallel processes), their features differ in the expected direction (attempts,
// gum force, glottic view), and the expert's run of `eti demo` verifies bit for bit and scores with the seed model.
// Plans are shortened by the skill files (speeds; the novice's two attempts, its recording cut after 9 s) to keep it
// short. The cut novice log has no meaningful trial time, so time is asserted on the plans
// (synthetic_operator_test: NoviceTakesLongerWithMoreAttemptsThanExpert), not here.
#include <gtest/gtest.h>

#include <fstream>

#include "eti/features/features.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using features::Feature;
using test::run_command;
using test::shell_quote;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

double value(const features::FeatureRow& row, Feature feature) {
  EXPECT_TRUE(row[feature].has_value()) << features::feature_name(feature);
  return row[feature].value_or(-1.0);
}

TEST(RecordedSkill, NoviceMakesMoreAttemptsAndLoadsTheGumsHarderExpertSeesMoreAndIsScored) {
  // ~1,200 simulated frames of the 2 mm scene: about half a minute in Release on an idle 2-core machine, 3-5x that
  // under the sanitizers, which the ASan job cannot afford; the recorder's own tests cover the machinery there.
  if (kSanitized) GTEST_SKIP() << "a recorded pair of trials is too slow under the sanitizers";
  test::TempDir dir;
  write_file(dir / "novice.json",
             R"({"preset": "novice", "speed": 3.0, "attempts": 2, "ett_speed_m_per_s": 0.03, "rocking_count": 2,)"
             R"( "repositions": 1, "style_spread": 0})");
  write_file(dir / "expert.json", R"({"preset": "expert", "speed": 5.0, "style_spread": 0})");
  const std::string novice_log = (dir / "novice.h5").string();
  const std::string expert_dir = (dir / "expert").string();
  const std::string novice = eti_command("record --scene term-coarse --threads 1 --duration 9 --input synthetic:" +
                                         shell_quote((dir / "novice.json").string()) + " -o " +
                                         shell_quote(novice_log) + " > " + shell_quote((dir / "novice.txt").string()));
  const std::string expert =
      eti_command("demo --scene term-coarse --threads 1 --operator " + shell_quote((dir / "expert.json").string()) +
                  " -o " + shell_quote(expert_dir));
  const auto result = run_command("((" + novice + ") & " + expert +
                                  "; demo=$?; wait $!; novice=$?; test $demo -eq 0 -a $novice -eq 0)");
  ASSERT_EQ(result.exit_status, 0) << result.stdout_text << result.stderr_text;
  EXPECT_NE(result.stdout_text.find("frames re-simulated and checked"), std::string::npos) << result.stdout_text;
  EXPECT_NE(result.stdout_text.find("seed table 6.2 model: score "), std::string::npos) << result.stdout_text;

  const features::FeatureRow n = features::extract_features(novice_log);
  const features::FeatureRow e = features::extract_features(dir / "expert" / "trial.h5");
  ASSERT_TRUE(n.log_error.empty()) << n.log_error;
  ASSERT_TRUE(e.log_error.empty()) << e.log_error;
  EXPECT_EQ(value(n, Feature::attempts), 2.0);
  EXPECT_EQ(value(e, Feature::attempts), 1.0);
  // Steered by sight (the operator follows the tube's observed tip), the expert's tube ends in the trachea.
  EXPECT_EQ(e.outcome, "trachea");
  // Both rest the blade on the upper gums as their fulcrum, the novice harder (gum_pivot 0.95: the shaft pressed
  // 5.7 mm into the ridge; the expert 0.4: 2.4 mm).
  EXPECT_GT(value(e, Feature::gum_force_max_N), 0.5);
  EXPECT_GT(value(n, Feature::gum_force_max_N), value(e, Feature::gum_force_max_N));
  EXPECT_GT(value(e, Feature::glottic_open_max_pct), value(n, Feature::glottic_open_max_pct));
}
}  // namespace
}  // namespace eti
