// #11's cohort test on recorded trials: 10 trainees x 5 trials recorded by the synthetic operator through the real
// `eti record` on term-coarse (two processes at a time), ratings of two raters from a known rule, then `eti cohort`
// end to end. About 12 CPU minutes (7 on 2 cores): the `long` suite (`ctest --preset long`), not the default one.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using test::run_command;
using test::shell_quote;

// Skill levels: 1 novice, 2 intermediate, 3 expert. Trainees T01-T03 are novices, T04-T07 intermediates,
// T08-T10 experts. Plans are shortened by the skill files (faster than the presets, as in RecordedSkill), and each
// trainee gets faster over its trials (the fifth 25 % faster than the first), which the learning curves show.
int skill_level(int trainee) { return trainee <= 3 ? 1 : (trainee <= 7 ? 2 : 3); }

std::string skill_file_text(int level, int trial) {
  const double faster = 1.0 + 0.0625 * trial;  // the fifth trial 25 % faster than the first (speed is at most 5)
  switch (level) {
    case 1:
      return fmt::format(R"({{"preset": "novice", "speed": {}, "attempts": 2, "rocking_count": 2, "repositions": 1}})",
                         2.8 * faster);
    case 2:
      return fmt::format(R"({{"preset": "intermediate", "speed": {}}})", 3.6 * faster);
    default:
      return fmt::format(R"({{"preset": "expert", "speed": {}}})", 4.0 * faster);
  }
}

// The known rating rule: rater R1 gives the trainee's skill level; R2 agrees except on each novice's last trial,
// which R2 rates 2 (the improvement R2 credits).
int rating(int rater, int trainee, int trial) {
  const int level = skill_level(trainee);
  if (rater == 2 && level == 1 && trial == 4) return 2;
  return level;
}

std::string trial_id(int trainee, int trial) { return fmt::format("T{:02d}-{}", trainee, trial + 1); }
int skill_level_of(const std::string& trial_id) { return skill_level(std::stoi(trial_id.substr(1, 2))); }

struct RecordedCohortRun {
  test::TempDir dir;
  test::CommandResult recording, cohort;
  std::string recorded;  // one line per trial
  eti::CsvTable output(const std::string& name) const {
    return eti::parse_csv(read_text_file(dir / "out" / name), name);
  }
};

// Records the 50 trials (two `eti record` processes at a time), writes the ratings, runs `eti cohort`.
void record_and_run_cohort(RecordedCohortRun& run) {
  const fs::path logs = run.dir / "logs";
  std::string commands;
  std::string ratings[2] = {"rater_id,trial_id,score,scale,time_utc,comment\n",
                            "rater_id,trial_id,score,scale,time_utc,comment\n"};
  for (int trainee = 1; trainee <= 10; ++trainee) {
    const std::string subject = fmt::format("T{:02d}", trainee);
    fs::create_directories(logs / subject);
    for (int trial = 0; trial < 5; ++trial) {
      const std::string id = trial_id(trainee, trial);
      const fs::path skill = run.dir / (id + ".json");
      write_text_atomically(skill, skill_file_text(skill_level(trainee), trial));
      // Every trial stops after 40 s of trial time at the latest (the slowest plan here takes about 20 s).
      commands += fmt::format(
          "{} record --scene term-coarse --threads 1 --duration 40 --seed {} --subject {} "
          "--input synthetic:{} -o {} > {} 2>&1\n",
          shell_quote(ETI_EXECUTABLE), 100 + 10 * trainee + trial, subject, shell_quote(skill.string()),
          shell_quote((logs / subject / (id + ".h5")).string()), shell_quote((run.dir / (id + ".txt")).string()));
      for (int rater = 1; rater <= 2; ++rater)
        ratings[rater - 1] +=
            fmt::format("R{},{},{},3,2026-12-21T00:00:00Z,\n", rater, id, rating(rater, trainee, trial));
    }
  }
  write_text_atomically(run.dir / "commands.txt", commands);
  write_text_atomically(run.dir / "ratings_R1.csv", ratings[0]);
  write_text_atomically(run.dir / "ratings_R2.csv", ratings[1]);
  run.recording = run_command("xargs -d '\\n' -P 2 -n 1 sh -c < " + shell_quote((run.dir / "commands.txt").string()));
  // What each recording printed: its summary line (frames, outcome, wall time), or its error.
  for (int trainee = 1; trainee <= 10; ++trainee)
    for (int trial = 0; trial < 5; ++trial) {
      const std::string id = trial_id(trainee, trial);
      const std::string printed = read_text_file(run.dir / (id + ".txt"));
      run.recorded += id + ": " + printed.substr(0, printed.find('\n')) + "\n";
    }
  std::cout << run.recorded;
  run.cohort = run_command(fmt::format(
      "{} cohort {} --model {} --ratings {} {} --workers 2 -o {}", shell_quote(ETI_EXECUTABLE),
      shell_quote(logs.string()), shell_quote((fs::path(ETI_SOURCE_DIR) / "models" / "seed-table-6.2.json").string()),
      shell_quote((run.dir / "ratings_R1.csv").string()), shell_quote((run.dir / "ratings_R2.csv").string()),
      shell_quote((run.dir / "out").string())));
}

void expect_every_trial_scored(const RecordedCohortRun& run) {
  const auto scores = run.output("scores.csv");
  ASSERT_EQ(scores.rows.size(), 50u);
  for (const auto& row : scores.rows)
    EXPECT_NE(row[scores.column("predicted_score")], "NA")
        << row[scores.column("trial_id")] << ": " << row[scores.column("warnings")];
  const auto trainees = run.output("trainees.csv");
  ASSERT_EQ(trainees.rows.size(), 10u);
  for (const auto& row : trainees.rows) EXPECT_EQ(row[trainees.column("trials")], "5");
  const std::string report = read_text_file(run.dir / "out" / "report.html");
  EXPECT_NE(report.find("data:image/png;base64,"), std::string::npos);
}

void expect_scores_follow_skill(const RecordedCohortRun& run) {
  const auto scores = run.output("scores.csv");
  std::map<int, std::vector<double>> by_level;
  for (const auto& row : scores.rows) {
    const std::string& score = row[scores.column("predicted_score")];
    if (score == "NA") continue;
    by_level[skill_level_of(row[scores.column("trial_id")])].push_back(std::stod(score));
  }
  auto mean = [](const std::vector<double>& v) {
    double sum = 0;
    for (double x : v) sum += x;
    return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
  };
  const double novice = mean(by_level[1]), intermediate = mean(by_level[2]), expert = mean(by_level[3]);
  std::cout << fmt::format("mean automated score: novice {:.2f}, intermediate {:.2f}, expert {:.2f}\n", novice,
                           intermediate, expert);
  EXPECT_LT(novice, expert);
  EXPECT_LE(novice, intermediate);
  EXPECT_LE(intermediate, expert);
}

void expect_novices_load_the_gums_and_experts_intubate(const RecordedCohortRun& run) {
  const auto features = run.output("features.csv");
  std::map<int, int> trials, in_trachea;
  std::map<int, double> gum_force_sum;
  for (const auto& row : features.rows) {
    const std::string& id = row[features.column("trial_id")];
    const int level = skill_level_of(id);
    const double gum_force = std::stod(row[features.column("gum_force_max_N")]);
    gum_force_sum[level] += gum_force;
    // Everyone presses the shaft onto the gums as the fulcrum (the seed's experts: 4.6 +- 2.4 N at most).
    EXPECT_GT(gum_force, 0.5) << id;
    ++trials[level];
    in_trachea[level] += row[features.column("outcome")] == "trachea" ? 1 : 0;
  }
  std::cout << fmt::format("mean max gum force: novice {:.2f} N, intermediate {:.2f}, expert {:.2f}\n",
                           gum_force_sum[1] / trials[1], gum_force_sum[2] / trials[2], gum_force_sum[3] / trials[3]);
  EXPECT_GT(gum_force_sum[1] / trials[1], gum_force_sum[3] / trials[3]);
  std::cout << fmt::format("tubes in the trachea: novice {} of {}, intermediate {} of {}, expert {} of {}\n",
                           in_trachea[1], trials[1], in_trachea[2], trials[2], in_trachea[3], trials[3]);
  // Experts place most tubes, novices (more esophageal misses) fewer.
  EXPECT_GE(in_trachea[3], 10);
  EXPECT_LT(in_trachea[1], in_trachea[3]);
}

// Novices miss into the esophagus (esophageal_miss_chance 0.3 in their preset; below the sniffing position the
// operator's miss goes through the esophageal entrance): those trials are flagged, and only those.
void expect_the_esophageal_trials_flagged(const RecordedCohortRun& run) {
  const auto features = run.output("features.csv");
  std::vector<std::string> esophageal;
  for (const auto& row : features.rows)
    if (row[features.column("outcome")] == "esophagus") esophageal.push_back(row[features.column("trial_id")]);
  std::cout << "trials in the esophagus:";
  for (const auto& id : esophageal) std::cout << " " << id;
  std::cout << "\n";
  ASSERT_FALSE(esophageal.empty());
  const auto flags = run.output("flags.csv");
  std::vector<std::string> flagged;
  for (const auto& row : flags.rows)
    if (row[flags.column("flag")] == "esophageal_placement") flagged.push_back(row[flags.column("trial_id")]);
  EXPECT_EQ(flagged, esophageal);
}

void expect_the_known_rater_agreement(const RecordedCohortRun& run) {
  const auto agreement = run.output("agreement.csv");
  std::map<std::string, std::string> value;
  for (const auto& row : agreement.rows)
    value[row[agreement.column("statistic")] + " " + row[agreement.column("raters")]] = row[agreement.column("value")];
  // R1 and R2 differ on 3 of 50 trials, by one level each: exact agreement 47/50.
  EXPECT_EQ(value["exact_agreement R1|R2"], "0.94");
  // Quadratic weighted kappa by hand: K = 3 levels, weights ((i-j)/2)^2 = 1/4 for a one-level disagreement.
  // Observed disagreement D_o = 3/50 * 1/4 = 0.015. Marginals (1,2,3): R1 15/20/15, R2 12/23/15 (of 50).
  // Expected disagreement D_e = sum_ij p1_i p2_j w_ij = [1/4 (15*23 + 20*12 + 20*15 + 15*23) + (15*15 + 15*12)] /
  // 2500 = (1/4 * 1230 + 405) / 2500 = 712.5 / 2500 = 0.285; kappa = 1 - 0.015 / 0.285 = 0.947368.
  EXPECT_EQ(value["weighted_kappa_quadratic R1|R2"], "0.947368");
  // The automated score agrees with the raters better than chance.
  EXPECT_GT(std::stod(value["weighted_kappa_quadratic automated|R1"]), 0.0);
}

// One test, not five: CTest runs every discovered test in its own process, and the recording is the cost.
TEST(RecordedCohort, TenTraineesFiveTrialsEachThroughRecordAndCohort) {
  RecordedCohortRun run;
  record_and_run_cohort(run);
  ASSERT_EQ(run.recording.exit_status, 0) << run.recorded << run.recording.stderr_text;
  ASSERT_EQ(run.cohort.exit_status, 0) << run.cohort.stdout_text << run.cohort.stderr_text;
  expect_every_trial_scored(run);
  expect_scores_follow_skill(run);
  expect_novices_load_the_gums_and_experts_intubate(run);
  expect_the_esophageal_trials_flagged(run);
  expect_the_known_rater_agreement(run);
  const auto replay = run_command(shell_quote(ETI_EXECUTABLE) + " replay --verify --threads 2 " +
                                  shell_quote((run.dir / "logs" / "T05" / "T05-3.h5").string()));
  EXPECT_EQ(replay.exit_status, 0) << replay.stdout_text << replay.stderr_text;
}
}  // namespace
}  // namespace eti
