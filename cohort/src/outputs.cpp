#include "eti/cohort/outputs.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "eti/cohort/agreement.hpp"
#include "eti/cohort/warnings.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/scoring/outcome.hpp"

namespace eti::cohort {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string number(const std::optional<double>& v, int digits = 6) {
  if (!v || !std::isfinite(*v)) return "NA";
  const double rounded = std::fabs(*v) < 1e-12 ? 0.0 : *v;  // no negative zeros
  return fmt::format("{:.{}g}", rounded, digits);
}

double least_squares_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) mx += x[i], my += y[i];
  mx /= static_cast<double>(x.size());
  my /= static_cast<double>(x.size());
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  return sxx > 0 ? sxy / sxx : kNaN;
}

void add_statistic(std::vector<AgreementRow>& out, std::string statistic, std::string raters, int items,
                   const std::function<double()>& compute) {
  AgreementRow row{std::move(statistic), std::move(raters), items, std::nullopt, ""};
  try {
    row.value = compute();
  } catch (const Error& error) {
    row.note = error.what();
  }
  out.push_back(std::move(row));
}
}  // namespace

std::map<std::string, std::map<std::string, int>> read_ratings(const std::vector<std::string>& files, int scale) {
  std::map<std::string, std::map<std::string, int>> ratings;
  for (const std::string& file : files) {
    const eti::CsvTable csv = eti::read_appended_csv_file(file);
    const std::size_t rater_col = csv.column("rater_id"), trial_col = csv.column("trial_id"),
                      score_col = csv.column("score"), scale_col = csv.column("scale");
    for (std::size_t r = 0; r < csv.rows.size(); ++r) {
      const auto& row = csv.rows[r];
      const std::size_t line = eti::CsvTable::record_number(r);
      int score = 0, row_scale = 0;
      try {
        std::size_t used = 0;
        score = std::stoi(row[score_col], &used);
        if (used != row[score_col].size()) throw std::invalid_argument("trailing");
        row_scale = std::stoi(row[scale_col], &used);
        if (used != row[scale_col].size()) throw std::invalid_argument("trailing");
      } catch (const std::exception&) {
        throw Error(fmt::format("{}: row {}: score and scale must be integers", file, line));
      }
      if (row_scale != scale)
        throw Error(fmt::format("{}: row {}: scale {} differs from the model's {}", file, line, row_scale, scale));
      if (score < 1 || score > scale)
        throw Error(fmt::format("{}: row {}: score {} outside 1..{}", file, line, score, scale));
      auto& by_rater = ratings[row[trial_col]];
      if (!by_rater.emplace(row[rater_col], score).second)
        throw Error(
            fmt::format("{}: row {}: rater '{}' rates trial '{}' twice", file, line, row[rater_col], row[trial_col]));
    }
  }
  return ratings;
}

namespace {
using Ratings = std::map<std::string, std::map<std::string, int>>;

// Scoring: readable rows only (an unreadable log has no ids to join on).
void score_readable_rows(const std::vector<features::FeatureRow>& rows, const scoring::ScoringModel& model,
                         CohortAnalysis* out) {
  scoring::FeatureTable table;
  table.source = "features.csv";
  for (const auto& column : features::kFeatureColumns) table.feature_names.emplace_back(column.name);
  std::vector<std::size_t> readable;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!rows[i].log_error.empty()) continue;
    if (!seen.insert(rows[i].trial_id).second)
      throw Error(fmt::format("trial_id '{}' appears in more than one log (second: {})", rows[i].trial_id,
                              rows[i].source.empty() ? "?" : rows[i].source));
    readable.push_back(i);
  }
  table.values.resize(static_cast<Eigen::Index>(readable.size()), static_cast<Eigen::Index>(features::kFeatureCount));
  for (std::size_t r = 0; r < readable.size(); ++r) {
    const auto& row = rows[readable[r]];
    table.trial_ids.push_back(row.trial_id);
    table.subject_ids.push_back(row.subject_id);
    try {
      table.outcomes.push_back(scoring::parse_outcome(row.outcome));
    } catch (const Error& error) {
      throw Error(
          fmt::format("{}: trial '{}': {}", row.source.empty() ? "features" : row.source, row.trial_id, error.what()));
    }
    for (std::size_t f = 0; f < features::kFeatureCount; ++f)
      table.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(f)) = row.values[f] ? *row.values[f] : kNaN;
  }
  const std::vector<scoring::TrialScore> scored = scoring::score_trials(model, table, true);
  out->scores.resize(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    out->scores[i].trial_id = rows[i].trial_id;
    out->scores[i].subject_id = rows[i].subject_id;
    if (!rows[i].log_error.empty()) out->scores[i].warnings.push_back("log unreadable: " + rows[i].log_error);
  }
  for (std::size_t r = 0; r < readable.size(); ++r) out->scores[readable[r]] = scored[r];
}

// The flag of a trial whose tube is not known to be in the trachea: one kind per outcome (cohort-outputs-v1.md).
std::string_view outcome_flag(const scoring::TrialOutcome& outcome) {
  if (!outcome) return "outcome_unknown";
  switch (*outcome) {
    case schema::Outcome::trachea:
      return {};
    case schema::Outcome::esophagus:
      return "esophageal_placement";
    case schema::Outcome::none:
      return "tube_not_placed";
    case schema::Outcome::aborted:
      return "trial_aborted";
  }
  return {};
}

void flag_trials(const std::vector<features::FeatureRow>& rows, double gum_force_limit_N, CohortAnalysis* out) {
  const auto gum = static_cast<std::size_t>(features::Feature::gum_force_max_N);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& row = rows[i];
    auto flag = [&](std::string kind, std::string detail) {
      out->flags.push_back({i, row.trial_id, row.subject_id, std::move(kind), std::move(detail)});
    };
    if (!row.log_error.empty()) {
      flag("unreadable_log", row.log_error);
      continue;
    }
    const scoring::TrialScore& score = out->scores[i];
    if (!scoring::in_trachea(score.outcome))
      flag(std::string(outcome_flag(score.outcome)),
           scoring::outcome_caveat(score.outcome) +
               (score.scored ? fmt::format(" Scored {}.", score.predicted_score) : std::string(" Not scored.")));
    if (row.values[gum] && *row.values[gum] > gum_force_limit_N)
      flag("excessive_gum_force",
           fmt::format("gum_force_max_N = {:.3g} N > {:g} N", *row.values[gum], gum_force_limit_N));
    for (const std::string& warning : score.warnings)
      flag(warning.find("outside the training range") != std::string::npos ? "extrapolated" : "not_scored", warning);
  }
}

// Counts, success rate, score trend and the terms that cost most over one trainee's trials (t.rows filled).
void summarise_trainee(const scoring::ScoringModel& model, const std::vector<scoring::TrialScore>& scores,
                       TraineeSummary& t) {
  std::vector<double> x, y;
  std::vector<double> cost(model.terms.size(), 0.0);
  for (int i : t.rows) {
    ++t.trials;
    const auto& s = scores[static_cast<std::size_t>(i)];
    t.successes += scoring::in_trachea(s.outcome);
    if (!s.scored) continue;
    ++t.scored;
    x.push_back(static_cast<double>(t.trials));
    y.push_back(s.predicted_score);
    for (std::size_t k = 0; k < cost.size() && k < s.contributions.size(); ++k) cost[k] += s.contributions[k];
  }
  t.success_rate = t.trials ? static_cast<double>(t.successes) / t.trials : 0.0;
  if (!y.empty()) {
    double sum = 0;
    for (double v : y) sum += v;
    t.mean_score = sum / static_cast<double>(y.size());
    t.first_score = y.front();
    t.last_score = y.back();
  }
  if (y.size() >= 2) t.score_slope_per_trial = least_squares_slope(x, y);
  std::vector<std::pair<std::string, double>> costs;
  for (std::size_t k = 0; k < cost.size(); ++k)
    if (t.scored && cost[k] / t.scored > 0) costs.emplace_back(model.terms[k].term.name(), cost[k] / t.scored);
  std::stable_sort(costs.begin(), costs.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  if (costs.size() > 3) costs.resize(3);
  t.top_costs = std::move(costs);
}

// Trainees (sorted by id); trial order = the order of the rows (sorted log paths).
void summarise_trainees(const std::vector<features::FeatureRow>& rows, const scoring::ScoringModel& model,
                        CohortAnalysis* out) {
  std::map<std::string, TraineeSummary> by_subject;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!rows[i].log_error.empty()) continue;
    TraineeSummary& t = by_subject[rows[i].subject_id];
    t.subject_id = rows[i].subject_id;
    t.rows.push_back(static_cast<int>(i));
  }
  for (auto& [id, t] : by_subject) {
    summarise_trainee(model, out->scores, t);
    out->trainees.push_back(t);
  }
}

// One rater's score of each readable row that rater rated, by row index.
std::map<std::size_t, int> scores_of(const std::string& rater, const std::vector<features::FeatureRow>& rows,
                                     const Ratings& ratings) {
  std::map<std::size_t, int> s;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!rows[i].log_error.empty()) continue;
    auto it = ratings.find(rows[i].trial_id);
    if (it == ratings.end()) continue;
    auto r = it->second.find(rater);
    if (r != it->second.end()) s[i] = r->second;
  }
  return s;
}

void agreement_between_pairs(const std::vector<features::FeatureRow>& rows, const Ratings& ratings, int scale,
                             CohortAnalysis* out) {
  for (std::size_t a = 0; a < out->raters.size(); ++a)
    for (std::size_t b = a + 1; b < out->raters.size(); ++b) {
      const auto sa = scores_of(out->raters[a], rows, ratings), sb = scores_of(out->raters[b], rows, ratings);
      std::vector<int> va, vb;
      for (const auto& [i, s] : sa)
        if (auto it = sb.find(i); it != sb.end()) va.push_back(s), vb.push_back(it->second);
      const std::string pair = out->raters[a] + "|" + out->raters[b];
      add_statistic(out->agreement, "weighted_kappa_quadratic", pair, static_cast<int>(va.size()),
                    [&] { return weighted_kappa(va, vb, scale); });
      add_statistic(out->agreement, "exact_agreement", pair, static_cast<int>(va.size()),
                    [&] { return exact_agreement(va, vb); });
    }
}

// ICC(2,1) over the trials every rater rated; Krippendorff's alpha over every rated trial.
void agreement_among_all(const std::vector<features::FeatureRow>& rows, const Ratings& ratings, CohortAnalysis* out) {
  std::vector<std::vector<std::optional<double>>> table_alpha;
  std::vector<std::vector<double>> table_icc;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!rows[i].log_error.empty()) continue;
    auto it = ratings.find(rows[i].trial_id);
    if (it == ratings.end()) continue;
    std::vector<std::optional<double>> item;
    std::vector<double> complete;
    for (const auto& rater : out->raters) {
      auto r = it->second.find(rater);
      item.push_back(r == it->second.end() ? std::nullopt : std::optional<double>(r->second));
      if (r != it->second.end()) complete.push_back(r->second);
    }
    if (complete.size() == out->raters.size()) table_icc.push_back(complete);
    table_alpha.push_back(std::move(item));
  }
  std::string all;
  for (const auto& r : out->raters) all += (all.empty() ? "" : "|") + r;
  add_statistic(out->agreement, "icc_2_1", all, static_cast<int>(table_icc.size()), [&] { return icc_2_1(table_icc); });
  add_statistic(out->agreement, "krippendorff_alpha_interval", all, static_cast<int>(table_alpha.size()),
                [&] { return krippendorff_alpha_interval(table_alpha); });
}

void agreement_with_automated(const std::vector<features::FeatureRow>& rows, const Ratings& ratings, int scale,
                              CohortAnalysis* out) {
  for (const auto& rater : out->raters) {
    std::vector<int> automated, human;
    for (const auto& [i, s] : scores_of(rater, rows, ratings))
      if (out->scores[i].scored) automated.push_back(out->scores[i].predicted_score), human.push_back(s);
    const std::string pair = "automated|" + rater;
    add_statistic(out->agreement, "weighted_kappa_quadratic", pair, static_cast<int>(automated.size()),
                  [&] { return weighted_kappa(automated, human, scale); });
    add_statistic(out->agreement, "exact_agreement", pair, static_cast<int>(automated.size()),
                  [&] { return exact_agreement(automated, human); });
  }
}

// Raters: inter-rater reliability over the trials in this cohort, and automated score vs each rater.
void rater_agreement(const std::vector<features::FeatureRow>& rows, const Ratings& ratings, int scale,
                     CohortAnalysis* out) {
  std::set<std::string> raters;
  for (const auto& row : rows)
    if (auto it = ratings.find(row.trial_id); row.log_error.empty() && it != ratings.end())
      for (const auto& [rater, score] : it->second) raters.insert(rater);
  out->raters.assign(raters.begin(), raters.end());
  agreement_between_pairs(rows, ratings, scale, out);
  if (out->raters.size() >= 2) agreement_among_all(rows, ratings, out);
  agreement_with_automated(rows, ratings, scale, out);
}
}  // namespace

CohortAnalysis analyse_cohort(const std::vector<features::FeatureRow>& rows, const scoring::ScoringModel& model,
                              const std::map<std::string, std::map<std::string, int>>& ratings,
                              double gum_force_limit_N, const std::optional<CompareOptions>& compare) {
  CohortAnalysis out;
  score_readable_rows(rows, model, &out);
  flag_trials(rows, gum_force_limit_N, &out);
  summarise_trainees(rows, model, &out);
  rater_agreement(rows, ratings, model.scale, &out);
  if (compare) {
    std::vector<features::FeatureRow> readable_rows;
    for (const auto& row : rows)
      if (row.log_error.empty()) readable_rows.push_back(row);
    out.comparison = compare_conditions(readable_rows, *compare);
  }
  out.rated_trials = ratings.size();
  out.ratings = ratings;
  out.warnings = cohort_warnings(rows, ratings, out);
  return out;
}

std::string trainees_csv(const CohortAnalysis& analysis) {
  std::string text =
      "subject_id,trials,scored,success_rate,mean_score,first_score,last_score,score_slope_per_trial,top_costs\n";
  for (const auto& t : analysis.trainees) {
    std::string costs;
    for (const auto& [term, logit] : t.top_costs)
      costs += fmt::format("{}{} (+{:.3g} logit)", costs.empty() ? "" : "; ", term, logit);
    text += fmt::format("{},{},{},{},{},{},{},{},{}\n", eti::csv_field(t.subject_id), t.trials, t.scored,
                        number(t.success_rate), number(t.mean_score), number(t.first_score), number(t.last_score),
                        number(t.score_slope_per_trial), eti::csv_field(costs));
  }
  return text;
}

std::string flags_csv(const CohortAnalysis& analysis) {
  std::string text = "trial_id,subject_id,flag,detail\n";
  for (const auto& f : analysis.flags)
    text += fmt::format("{},{},{},{}\n", eti::csv_field(f.trial_id), eti::csv_field(f.subject_id), f.kind,
                        eti::csv_field(f.detail));
  return text;
}

std::string agreement_csv(const CohortAnalysis& analysis) {
  std::string text = "statistic,raters,items,value,note\n";
  for (const auto& a : analysis.agreement)
    text += fmt::format("{},{},{},{},{}\n", a.statistic, eti::csv_field(a.raters), a.items, number(a.value),
                        eti::csv_field(a.note));
  return text;
}
}  // namespace eti::cohort
