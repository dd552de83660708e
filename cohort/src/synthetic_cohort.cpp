#include "eti/cohort/synthetic_cohort.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "eti/common/atomic_file.hpp"
#include "eti/features/synthetic_trial.hpp"

namespace eti::cohort {

std::vector<SyntheticTrialPlan> plan_synthetic_cohort(const SyntheticCohortOptions& options) {
  std::vector<SyntheticTrialPlan> plans;
  int serial = 0;
  for (int s = 0; s < options.trainees; ++s) {
    const double base = options.trainees > 1 ? 0.05 + 0.8 * s / (options.trainees - 1) : 0.5;
    for (int t = 0; t < options.trials_per_trainee; ++t, ++serial) {
      SyntheticTrialPlan p;
      p.subject_id = fmt::format("S{:02d}", s + 1);
      p.trial_id = fmt::format("S{:02d}-T{:02d}", s + 1, t + 1);
      p.condition = t % 2 == 0 ? "term" : "preterm";
      p.skill = std::min(1.0, base + 0.04 * t);
      p.duration_s = (55 - 42 * p.skill) * (p.condition == "preterm" ? 1.15 : 1.0);
      p.rocking_amplitude_deg = 10 - 7 * p.skill;
      p.gum_force_factor = 1 + 2 * (1 - p.skill);
      p.esophageal = t == 0 && base < 0.2;
      for (int r = 0; r < options.raters; ++r) {
        int score = p.duration_s < 25 + 3 * r ? 3 : p.duration_s > 42 - 3 * r ? 1 : 2;
        if (r >= 2 && serial % 7 == 0) score = std::min(3, score + 1);
        p.rater_scores.push_back(score);
      }
      plans.push_back(std::move(p));
    }
  }
  return plans;
}

std::vector<SyntheticTrialPlan> write_synthetic_cohort(const std::filesystem::path& dir,
                                                       const SyntheticCohortOptions& options) {
  const auto plans = plan_synthetic_cohort(options);
  std::vector<std::string> ratings(static_cast<std::size_t>(options.raters),
                                   "rater_id,trial_id,score,scale,time_utc,comment\n");
  std::uint64_t seed = options.seed;
  for (const auto& p : plans) {
    features::SyntheticTrialOptions trial;
    trial.duration_s = p.duration_s;
    trial.rocking_amplitude_deg = p.rocking_amplitude_deg;
    trial.seed = seed++;
    trial.frame_rate_hz = 30.0;  // small logs: the features do not need 60 Hz here
    features::TrialLogContent content = features::make_synthetic_trial(trial);
    content.trial_id = p.trial_id;
    content.subject_id = p.subject_id;
    content.condition = p.condition;
    for (double& f : content.probes_f64.at("gum_force_N")) f *= p.gum_force_factor;
    if (p.esophageal) content.outcome_result = "esophagus";
    std::filesystem::create_directories(dir / p.subject_id);
    features::write_trial_log(dir / p.subject_id / (p.trial_id + ".h5"), content);
    for (int r = 0; r < options.raters; ++r)
      ratings[static_cast<std::size_t>(r)] += fmt::format("R{},{},{},3,2026-12-12T00:00:00Z,\n", r + 1, p.trial_id,
                                                          p.rater_scores[static_cast<std::size_t>(r)]);
  }
  for (int r = 0; r < options.raters; ++r)
    write_text_atomically(dir / fmt::format("ratings_R{}.csv", r + 1), ratings[static_cast<std::size_t>(r)]);
  return plans;
}
}  // namespace eti::cohort
