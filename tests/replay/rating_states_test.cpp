// eti rate draws re-simulated states: run_rating_session opens a StateSource for each trial it shows (the factory
// is asked once per trial, with that trial's log), and a trial the factory cannot open is drawn from its log, with
// a status line saying so and no path on screen (blind mode).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "eti/common/error.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/rating_session.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "trial_log_fixture.hpp"

namespace eti::render {
namespace {
namespace fs = std::filesystem;

// Never asked for a state: the minimal test logs carry no buildable anatomy, so the views ignore states.
class UnusedStates : public StateSource {
 public:
  const sim::State& state_at(std::size_t) override { throw Error("not expected"); }
};

TEST(RatingStates, EachShownTrialOpensItsReSimulationAndAFailureFallsBackToTheLog) {
  test::TempDir dir;
  fs::create_directories(dir / "cohort");
  for (int i = 0; i < 2; ++i) {
    test::MinimalLogOptions log;
    log.trial_id = fmt::format("T{}", i);
    log.subject_id = "SECRET-SUBJECT";
    test::write_minimal_trial_log(dir / "cohort" / fmt::format("t{}.h5", i), log);
  }
  RatingSessionOptions options;
  options.cohort_dir = dir / "cohort";
  options.rater_id = "r";
  options.blind = true;
  options.ratings_csv = dir / "ratings.csv";
  RatingSession session(options);
  std::vector<fs::path> asked;
  const StateSourceFactory factory = [&](const fs::path& log) -> std::unique_ptr<StateSource> {
    asked.push_back(log);
    if (log.filename() == "t1.h5") throw Error(fmt::format("{}: cannot re-simulate its scene", log.string()));
    return std::make_unique<UnusedStates>();
  };
  auto context = create_offscreen_context(GlBackend::automatic);
  ScriptedFrontEnd front(std::vector<int>{'3', '4'});
  const RatingRunResult run = run_rating_session(session, front, *context, 160, 120, 33, factory);
  EXPECT_TRUE(run.completed);
  EXPECT_EQ(run.rated_now, 2u);
  ASSERT_EQ(asked.size(), 2u);
  std::vector<std::string> names = {asked[0].filename().string(), asked[1].filename().string()};
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"t0.h5", "t1.h5"}));
  // Frames of the trial that could not be re-simulated say so; those of the other do not; no path is shown.
  size_t from_log = 0;
  for (const auto& texts : front.shown_texts())
    for (const std::string& text : texts) {
      if (text.find("drawn from the log") != std::string::npos) ++from_log;
      EXPECT_EQ(text.find(".h5"), std::string::npos) << text;
      EXPECT_EQ(text.find("SECRET"), std::string::npos) << text;
    }
  EXPECT_GE(from_log, 1u);
  EXPECT_LT(from_log, front.shown_texts().size());
}
}  // namespace
}  // namespace eti::render
