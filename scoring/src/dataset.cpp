#include "eti/scoring/dataset.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <map>
#include <set>
#include <unordered_map>

#include "eti/common/error.hpp"

namespace eti::scoring {
namespace {
// Lists at most a few items in a message, then "and N more".
std::string short_list(const std::vector<std::string>& items, std::size_t limit = 5) {
  std::string text;
  for (std::size_t i = 0; i < items.size() && i < limit; ++i) text += (i ? ", " : "") + items[i];
  if (items.size() > limit) text += fmt::format(" and {} more", items.size() - limit);
  return text;
}

int parse_int(const std::string& text, bool* ok) {
  bool number_ok = false;
  const std::optional<double> value = parse_number_or_na(text, &number_ok);
  *ok = number_ok && value && std::isfinite(*value) && *value == std::floor(*value) && std::fabs(*value) < 1e9;
  return *ok ? static_cast<int>(*value) : 0;
}
}  // namespace

const std::vector<std::string>& contract_feature_names() {
  static const std::vector<std::string> names = {"gum_force_max_N",
                                                 "gum_force_mean_N",
                                                 "depth_max_cm",
                                                 "depth_mean_cm",
                                                 "pitch_peaks",
                                                 "yaw_peaks",
                                                 "pitch_rocking_deg",
                                                 "yaw_rocking_deg",
                                                 "attempts",
                                                 "trial_time_s",
                                                 "glottic_open_max_pct",
                                                 "glottic_open_mean_pct",
                                                 "ett_velocity_max_cm_per_s",
                                                 "ett_velocity_mean_cm_per_s",
                                                 "head_angle_deg",
                                                 "ett_attempts",
                                                 "blade_slips"};
  return names;
}

FeatureTable read_feature_table(const CsvTable& csv, const std::vector<std::string>& feature_names) {
  FeatureTable table;
  table.source = csv.source;
  std::vector<std::string> missing;
  for (const char* id : {"trial_id", "subject_id"})
    if (!csv.find_column(id)) missing.emplace_back(id);
  for (const std::string& name : feature_names)
    if (!csv.find_column(name)) missing.push_back(name);
  if (!missing.empty()) throw Error(fmt::format("{}: missing column(s): {}", csv.source, short_list(missing, 20)));
  std::set<std::string> requested;
  for (const std::string& name : feature_names)
    if (!requested.insert(name).second) throw Error(fmt::format("feature '{}' requested twice", name));
  if (csv.rows.empty()) throw Error(fmt::format("{}: no data rows", csv.source));

  const std::size_t trial_col = csv.column("trial_id");
  const std::size_t subject_col = csv.column("subject_id");
  const std::optional<std::size_t> version_col = csv.find_column("features_version");
  const std::optional<std::size_t> outcome_col = csv.find_column("outcome");
  table.feature_names = feature_names;
  table.values.resize(static_cast<Eigen::Index>(csv.rows.size()), static_cast<Eigen::Index>(feature_names.size()));
  std::unordered_map<std::string, std::size_t> first_row;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    const auto& row = csv.rows[r];
    const std::size_t record = CsvTable::record_number(r);
    if (row[trial_col].empty()) throw Error(fmt::format("{}: row {}: empty trial_id", csv.source, record));
    if (row[subject_col].empty()) throw Error(fmt::format("{}: row {}: empty subject_id", csv.source, record));
    const auto [it, inserted] = first_row.emplace(row[trial_col], record);
    if (!inserted)
      throw Error(
          fmt::format("{}: rows {} and {}: duplicated trial_id '{}'", csv.source, it->second, record, row[trial_col]));
    table.trial_ids.push_back(row[trial_col]);
    table.subject_ids.push_back(row[subject_col]);
    try {
      table.outcomes.push_back(outcome_col ? parse_outcome(row[*outcome_col]) : std::nullopt);
    } catch (const Error& error) {
      throw Error(fmt::format("{}: row {}, column 'outcome': {}", csv.source, record, error.what()));
    }
    if (version_col) {
      const std::string& version = row[*version_col];
      if (r == 0)
        table.features_version = version;
      else if (version != table.features_version)
        throw Error(fmt::format("{}: row {}: features_version '{}' differs from '{}' in row 2", csv.source, record,
                                version, table.features_version));
    }
    for (std::size_t f = 0; f < feature_names.size(); ++f) {
      const std::string& text = row[csv.column(feature_names[f])];
      bool ok = false;
      const std::optional<double> value = parse_number_or_na(text, &ok);
      if (!ok)
        throw Error(fmt::format("{}: row {}, column '{}': '{}' is not a number or NA", csv.source, record,
                                feature_names[f], text));
      table.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(f)) = value ? *value : std::nan("");
    }
  }
  return table;
}

namespace {
struct RatingColumns {
  std::size_t rater, trial, score, scale;
};

// The chosen rater's score of each trial they rated, with the ratings file's record number.
struct RaterScores {
  std::string rater;
  std::unordered_map<std::string, std::pair<int, std::size_t>> score_of_trial;  // trial -> (score, record)
};

RatingColumns rating_columns(const CsvTable& ratings_csv) {
  std::vector<std::string> missing;
  for (const char* name : {"rater_id", "trial_id", "score", "scale"})
    if (!ratings_csv.find_column(name)) missing.emplace_back(name);
  if (!missing.empty()) throw Error(fmt::format("{}: missing column(s): {}", ratings_csv.source, short_list(missing)));
  return {ratings_csv.column("rater_id"), ratings_csv.column("trial_id"), ratings_csv.column("score"),
          ratings_csv.column("scale")};
}

std::string choose_rater(const CsvTable& ratings_csv, const RatingColumns& columns, const TrainingOptions& options) {
  const std::string& rsrc = ratings_csv.source;
  std::set<std::string> raters;
  for (const auto& row : ratings_csv.rows) raters.insert(row[columns.rater]);
  if (raters.empty()) throw Error(fmt::format("{}: no ratings", rsrc));
  if (!options.rater && raters.size() > 1)
    throw Error(fmt::format("{}: ratings from {} raters ({}); choose one with --rater", rsrc, raters.size(),
                            short_list({raters.begin(), raters.end()})));
  if (options.rater && !raters.count(*options.rater))
    throw Error(fmt::format("{}: no ratings by rater '{}'", rsrc, *options.rater));
  return options.rater ? *options.rater : *raters.begin();
}

// Ratings: pick the rater, check scale and score, one rating per trial.
RaterScores read_rater_scores(const CsvTable& ratings_csv, const RatingColumns& columns,
                              const TrainingOptions& options) {
  const std::string& rsrc = ratings_csv.source;
  RaterScores out{choose_rater(ratings_csv, columns, options), {}};
  for (std::size_t r = 0; r < ratings_csv.rows.size(); ++r) {
    const auto& row = ratings_csv.rows[r];
    if (row[columns.rater] != out.rater) continue;
    const std::size_t record = CsvTable::record_number(r);
    bool ok = false;
    const int scale = parse_int(row[columns.scale], &ok);
    if (!ok || scale != options.scale)
      throw Error(fmt::format("{}: row {}: scale '{}' does not match --scale {}", rsrc, record, row[columns.scale],
                              options.scale));
    const int score = parse_int(row[columns.score], &ok);
    if (!ok || score < 1 || score > options.scale)
      throw Error(fmt::format("{}: row {}: score '{}' is outside the scale 1..{}", rsrc, record, row[columns.score],
                              options.scale));
    const auto [it, inserted] = out.score_of_trial.emplace(row[columns.trial], std::make_pair(score, record));
    if (!inserted)
      throw Error(fmt::format("{}: rows {} and {}: trial '{}' rated twice by rater '{}'", rsrc, it->second.second,
                              record, row[columns.trial], out.rater));
  }
  return out;
}

// Join: every trial needs a rating and every rating a trial.
void check_join(const FeatureTable& features, const CsvTable& ratings_csv, const RatingColumns& columns,
                const RaterScores& rated) {
  const std::string& rsrc = ratings_csv.source;
  std::vector<std::string> unrated;
  std::set<std::string> feature_trials(features.trial_ids.begin(), features.trial_ids.end());
  for (const std::string& trial : features.trial_ids)
    if (!rated.score_of_trial.count(trial)) unrated.push_back(trial);
  if (!unrated.empty())
    throw Error(fmt::format("{} trial(s) in {} have no rating by '{}' in {}: {}", unrated.size(), features.source,
                            rated.rater, rsrc, short_list(unrated)));
  std::vector<std::string> orphans;
  for (std::size_t r = 0; r < ratings_csv.rows.size(); ++r) {
    const auto& row = ratings_csv.rows[r];
    if (row[columns.rater] == rated.rater && !feature_trials.count(row[columns.trial]))
      orphans.push_back(fmt::format("'{}' (row {})", row[columns.trial], CsvTable::record_number(r)));
  }
  if (!orphans.empty())
    throw Error(fmt::format("{} rating(s) in {} have no trial in {}: {}", orphans.size(), rsrc, features.source,
                            short_list(orphans)));
}

// Which feature columns and trials survive the missing-value policy.
struct KeptCells {
  std::vector<bool> feature, trial;
};

// Missing feature values: error (default), or a documented, reported drop.
KeptCells apply_missing_policy(const FeatureTable& features, const TrainingOptions& options, TrainingData& data) {
  KeptCells kept{std::vector<bool>(features.feature_names.size(), true),
                 std::vector<bool>(features.trial_ids.size(), true)};
  for (std::size_t f = 0; f < features.feature_names.size(); ++f) {
    std::vector<std::string> bad_rows;
    for (Eigen::Index r = 0; r < features.values.rows(); ++r)
      if (!std::isfinite(features.values(r, static_cast<Eigen::Index>(f))))
        bad_rows.push_back(fmt::format("{} (trial '{}')", CsvTable::record_number(static_cast<std::size_t>(r)),
                                       features.trial_ids[static_cast<std::size_t>(r)]));
    if (bad_rows.empty()) continue;
    switch (options.missing) {
      case MissingFeaturePolicy::error:
        throw Error(
            fmt::format("{}: column '{}' is NA/NaN/infinite in {} row(s): {} (use --missing drop-trial or "
                        "drop-feature)",
                        features.source, features.feature_names[f], bad_rows.size(), short_list(bad_rows)));
      case MissingFeaturePolicy::drop_feature:
        kept.feature[f] = false;
        data.warnings.push_back(fmt::format("feature '{}' dropped: NA/NaN in {} row(s): {}", features.feature_names[f],
                                            bad_rows.size(), short_list(bad_rows)));
        break;
      case MissingFeaturePolicy::drop_trial:
        for (Eigen::Index r = 0; r < features.values.rows(); ++r)
          if (!std::isfinite(features.values(r, static_cast<Eigen::Index>(f))))
            kept.trial[static_cast<std::size_t>(r)] = false;
        data.warnings.push_back(fmt::format("{} trial(s) dropped for NA/NaN '{}': {}", bad_rows.size(),
                                            features.feature_names[f], short_list(bad_rows)));
        break;
    }
  }
  return kept;
}

// Fills the design matrix, trial ids and subject clusters of the kept cells; returns each kept trial's score.
std::vector<int> fill_kept_trials(const FeatureTable& features, const KeptCells& kept, const RaterScores& rated,
                                  TrainingData& data) {
  std::vector<Eigen::Index> feature_cols;
  for (std::size_t f = 0; f < kept.feature.size(); ++f)
    if (kept.feature[f]) {
      feature_cols.push_back(static_cast<Eigen::Index>(f));
      data.feature_names.push_back(features.feature_names[f]);
    }
  if (feature_cols.empty()) throw Error("no feature column left after dropping NA features");

  std::vector<int> scores;
  std::map<std::string, int> subject_index;
  std::vector<Eigen::Index> kept_rows;
  for (std::size_t r = 0; r < features.trial_ids.size(); ++r) {
    if (!kept.trial[r]) continue;
    kept_rows.push_back(static_cast<Eigen::Index>(r));
    data.trial_ids.push_back(features.trial_ids[r]);
    scores.push_back(rated.score_of_trial.at(features.trial_ids[r]).first);
    const auto [it, inserted] = subject_index.emplace(features.subject_ids[r], data.subject_names.size());
    if (inserted) data.subject_names.push_back(features.subject_ids[r]);
    data.cluster.push_back(it->second);
  }
  if (kept_rows.empty()) throw Error("no trials left after dropping trials with NA features");
  data.x.resize(static_cast<Eigen::Index>(kept_rows.size()), static_cast<Eigen::Index>(feature_cols.size()));
  for (std::size_t r = 0; r < kept_rows.size(); ++r)
    for (std::size_t f = 0; f < feature_cols.size(); ++f)
      data.x(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(f)) =
          features.values(kept_rows[r], feature_cols[f]);
  return scores;
}

// Subjects with a single trial: bad input unless allowed.
void check_single_trial_subjects(const std::string& features_source, const TrainingOptions& options,
                                 TrainingData& data) {
  std::vector<int> trials_per_subject(data.subject_names.size(), 0);
  for (int c : data.cluster) ++trials_per_subject[static_cast<std::size_t>(c)];
  std::vector<std::string> singles;
  for (std::size_t s = 0; s < trials_per_subject.size(); ++s)
    if (trials_per_subject[s] == 1) singles.push_back("'" + data.subject_names[s] + "'");
  if (singles.empty()) return;
  if (!options.allow_single_trial_subjects)
    throw Error(fmt::format("{}: {} subject(s) with a single trial: {} (use --allow-single-trial-subjects)",
                            features_source, singles.size(), short_list(singles)));
  data.warnings.push_back(fmt::format("{} subject(s) with a single trial: {}", singles.size(), short_list(singles)));
}

// Levels: observed scores become consecutive categories; unobserved declared levels are dropped.
void assign_levels(const std::vector<int>& scores, const std::string& ratings_source, const TrainingOptions& options,
                   TrainingData& data) {
  std::set<int> observed(scores.begin(), scores.end());
  if (observed.size() < 2)
    throw Error(fmt::format("{}: fewer than two observed score levels (only {}) on the {}-point scale", ratings_source,
                            fmt::join(observed, ", "), options.scale));
  data.level_scores.assign(observed.begin(), observed.end());
  std::vector<std::string> dropped;
  for (int level = 1; level <= options.scale; ++level)
    if (!observed.count(level)) dropped.push_back(std::to_string(level));
  if (!dropped.empty())
    data.warnings.push_back(
        fmt::format("declared score level(s) {} of the {}-point scale have no observations and "
                    "are dropped",
                    short_list(dropped, 20), options.scale));
  for (int score : scores) {
    int category = 0;
    while (data.level_scores[static_cast<std::size_t>(category)] != score) ++category;
    data.category.push_back(category);
  }
}
}  // namespace

TrainingData make_training_data(const CsvTable& features_csv, const CsvTable& ratings_csv,
                                const TrainingOptions& options) {
  if (options.scale < 2) throw Error(fmt::format("--scale must be at least 2 (got {})", options.scale));
  const FeatureTable features = read_feature_table(features_csv, options.features);
  const RatingColumns columns = rating_columns(ratings_csv);
  const RaterScores rated = read_rater_scores(ratings_csv, columns, options);
  check_join(features, ratings_csv, columns, rated);

  TrainingData data;
  data.scale = options.scale;
  data.features_version = features.features_version;
  const KeptCells kept = apply_missing_policy(features, options, data);
  const std::vector<int> scores = fill_kept_trials(features, kept, rated, data);
  check_single_trial_subjects(features.source, options, data);
  assign_levels(scores, ratings_csv.source, options, data);
  return data;
}

TrainingData load_training_data(const std::filesystem::path& features_csv, const std::filesystem::path& ratings_csv,
                                const TrainingOptions& options) {
  return make_training_data(read_csv_file(features_csv), read_appended_csv_file(ratings_csv), options);
}
}  // namespace eti::scoring
