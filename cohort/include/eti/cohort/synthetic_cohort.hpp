#pragma once
// A synthetic cohort for tests, the benchmark and the workflow demo: trial logs from the analytic generator
// (features/synthetic_trial.hpp, not the simulator) with a skill level per trainee that improves over trials, and
// ratings CSVs from a known rule. Stand-in until the synthetic operator produces recorded trials.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace eti::cohort {

struct SyntheticCohortOptions {
  int trainees = 10;
  int trials_per_trainee = 5;
  std::uint64_t seed = 7;
  int raters = 2;  // ratings_R1.csv .. ratings_R<raters>.csv
};

struct SyntheticTrialPlan {
  std::string subject_id, trial_id, condition;
  double skill = 0;  // 0 novice .. 1 expert
  double duration_s = 0, rocking_amplitude_deg = 0, gum_force_factor = 1;
  bool esophageal = false;
  std::vector<int> rater_scores;  // per rater, 1..3
};

/// The known rule. skill = base (spread over the trainees, 0.05..0.85) + 0.04 per trial; duration 55 - 42 skill
/// seconds (x1.15 for condition "preterm", every second trial); blade rocking 10 - 7 skill degrees; gum force x
/// (1 + 2 (1 - skill)); the first trial of a trainee with base skill < 0.2 ends in the esophagus.
/// Rater r's score: 3 if duration < 25 + 3(r-1) s, 1 if duration > 42 - 3(r-1) s, else 2; rater 3 and above move
/// every seventh trial up one level (capped at 3).
std::vector<SyntheticTrialPlan> plan_synthetic_cohort(const SyntheticCohortOptions& options);

/// Writes <dir>/<subject>/<trial>.h5 for every plan and <dir>/ratings_R<r>.csv; returns the plans.
std::vector<SyntheticTrialPlan> write_synthetic_cohort(const std::filesystem::path& dir,
                                                       const SyntheticCohortOptions& options);
}  // namespace eti::cohort
