#include "eti/cohort/report.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "eti/cohort/charts.hpp"
#include "eti/cohort/warnings.hpp"
#include "eti/scoring/outcome.hpp"

namespace fs = std::filesystem;

namespace eti::cohort {
namespace {
std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string num(const std::optional<double>& v, int digits = 3) {
  if (!v || !std::isfinite(*v)) return "NA";
  return fmt::format("{:.{}g}", std::fabs(*v) < 1e-12 ? 0.0 : *v, digits);
}

std::string image(const std::string& png, const std::string& alt) {
  return fmt::format("<img class=\"chart\" alt=\"{}\" src=\"data:image/png;base64,{}\">\n", escape(alt), base64(png));
}

// Rendered views of a trial: files beside the log that share its stem (e.g. T001.h5 -> T001.mp4, T001.views.png).
std::vector<fs::path> rendered_views(const std::string& log) {
  std::vector<fs::path> views;
  const fs::path path(log);
  std::error_code error;
  if (path.parent_path().empty() || !fs::is_directory(path.parent_path(), error)) return views;
  const std::string stem = path.stem().string();
  for (const auto& entry : fs::directory_iterator(path.parent_path(), error)) {
    const fs::path p = entry.path();
    const std::string ext = p.extension().string();
    if (p == path || !(ext == ".png" || ext == ".mp4" || ext == ".webm" || ext == ".html")) continue;
    if (p.filename().string().rfind(stem + ".", 0) == 0) views.push_back(p);
  }
  std::sort(views.begin(), views.end());
  return views;
}

constexpr const char* kStyle = R"(body{font-family:sans-serif;margin:2em;color:#222;max-width:1100px}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}
th{background:#eef}td.l,th.l{text-align:left}.chart{display:block;margin:0.5em 0;border:1px solid #ddd}
.trainee{margin-bottom:2em}.flag{color:#a00}tr.not-trachea{background:#fee}.small{font-size:90%;color:#555})";
std::string header(const std::vector<features::FeatureRow>& rows, const scoring::ScoringModel& model,
                   const CohortAnalysis& analysis, const CohortOptions& options) {
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>ETI cohort report</title>\n";
  h += fmt::format("<style>{}</style></head><body>\n", kStyle);
  std::size_t scored = 0;
  for (const auto& s : analysis.scores) scored += s.scored;
  h += "<h1>ETI cohort report</h1>\n";
  h += fmt::format(
      "<p class=\"small\">{} trials of {} trainees, {} scored with the model {} ({} terms, {}-point scale); features "
      "version {}.</p>\n",
      rows.size(), analysis.trainees.size(), scored, escape(fs::path(options.model).filename().string()),
      model.terms.size(), model.scale, escape(std::string(features::kFeaturesVersion)));
  return h;
}

std::string overview(const CohortAnalysis& analysis) {
  std::string h =
      "<h2>Overview</h2>\n<table id=\"overview\"><tr><th class=\"l\">trainee</th><th>trials</th><th>scored</th>"
      "<th>success rate</th><th>mean score</th><th>first</th><th>last</th><th>trend (score/trial)</th>"
      "<th class=\"l\">terms that cost most (mean logit toward lower scores)</th></tr>\n";
  for (const auto& t : analysis.trainees) {
    std::string costs;
    for (const auto& [term, logit] : t.top_costs)
      costs += fmt::format("{}{} (+{:.3g})", costs.empty() ? "" : "; ", escape(term), logit);
    h += fmt::format(
        "<tr><td class=\"l\"><a href=\"#trainee-{0}\">{0}</a></td><td>{1}</td><td>{2}</td><td>{3:.0f}%</td><td>{4}</td>"
        "<td>{5}</td><td>{6}</td><td>{7}</td><td class=\"l\">{8}</td></tr>\n",
        escape(t.subject_id), t.trials, t.scored, 100 * t.success_rate, num(t.mean_score), num(t.first_score),
        num(t.last_score), num(t.score_slope_per_trial), costs);
  }
  h += "</table>\n";
  return h;
}

std::string score_distribution(const scoring::ScoringModel& model, const CohortAnalysis& analysis) {
  std::vector<std::string> labels;
  std::vector<double> counts;
  for (int level : model.level_scores) {
    labels.push_back(fmt::format("score {}", level));
    double c = 0;
    for (const auto& s : analysis.scores) c += s.scored && s.predicted_score == level;
    counts.push_back(c);
  }
  int scored = 0, not_in_trachea = 0;
  for (const auto& s : analysis.scores) {
    scored += s.scored;
    not_in_trachea += s.scored && !scoring::in_trachea(s.outcome);
  }
  const std::string note =
      not_in_trachea == 0
          ? std::string("<p id=\"outcome-note\">Every scored trial ended with the tube in the trachea.</p>\n")
          : fmt::format(
                "<p id=\"outcome-note\" class=\"flag\">{} of the {} scored trials did not end with the tube in the "
                "trachea (or give no outcome). The model does not see the outcome: their scores are marked beside "
                "the outcome in the trainees' trial tables and flagged.</p>\n",
                not_in_trachea, scored);
  return "<h2>Score distribution</h2>\n" +
         image(bar_chart_png("Predicted scores", labels, counts, "trials"), "score distribution") + note;
}

// Mean and SD of each feature over the readable trials of the cohort (NaN when no trial has it).
struct CohortFeatureStats {
  std::vector<double> mean = std::vector<double>(features::kFeatureCount, 0);
  std::vector<double> sd = std::vector<double>(features::kFeatureCount, 0);
};

CohortFeatureStats cohort_feature_stats(const std::vector<features::FeatureRow>& rows) {
  CohortFeatureStats stats;
  std::vector<double>& mean = stats.mean;
  std::vector<double>& sd = stats.sd;
  for (std::size_t f = 0; f < features::kFeatureCount; ++f) {
    std::vector<double> v;
    for (const auto& r : rows)
      if (r.log_error.empty() && r.values[f]) v.push_back(*r.values[f]);
    if (v.empty()) {
      mean[f] = sd[f] = NAN;
      continue;
    }
    for (double x : v) mean[f] += x / static_cast<double>(v.size());
    for (double x : v) sd[f] += (x - mean[f]) * (x - mean[f]);
    sd[f] = v.size() > 1 ? std::sqrt(sd[f] / static_cast<double>(v.size() - 1)) : NAN;
  }
  return stats;
}

// What the trainee sections read besides the trainee itself.
struct TraineeContext {
  const std::vector<features::FeatureRow>& rows;
  const scoring::ScoringModel& model;
  const CohortAnalysis& analysis;
  CohortFeatureStats stats;
};

// Predicted and expected (probability-weighted) score of each scored trial, in trial order.
std::string learning_curve(const TraineeSummary& t, const TraineeContext& context) {
  const std::vector<int>& levels = context.model.level_scores;
  const double y_min = levels.empty() ? 0 : levels.front();
  const double y_max = levels.empty() ? 1 : levels.back();
  Series predicted{"predicted", {}, {}, false}, expected{"expected", {}, {}, true};
  int number = 0;
  for (int i : t.rows) {
    ++number;
    const auto& s = context.analysis.scores[static_cast<std::size_t>(i)];
    if (!s.scored) continue;
    double e = 0;
    for (std::size_t k = 0; k < s.probabilities.size() && k < levels.size(); ++k) e += s.probabilities[k] * levels[k];
    predicted.x.push_back(number);
    predicted.y.push_back(s.predicted_score);
    expected.x.push_back(number);
    expected.y.push_back(e);
  }
  if (predicted.x.empty()) return {};
  return image(line_chart_png(fmt::format("Learning curve: {}", t.subject_id), {predicted, expected}, y_min,
                              y_max > y_min ? y_max : y_min + 1, "trial number", "score"),
               "learning curve " + t.subject_id);
}

// The trainee's mean of each feature as a z score against the cohort: a chart and a table.
std::string features_against_cohort(const TraineeSummary& t, const TraineeContext& context) {
  const CohortFeatureStats& stats = context.stats;
  std::vector<std::string> labels;
  std::vector<double> z;
  std::string table =
      "<table class=\"features\"><tr><th class=\"l\">feature</th><th>trainee mean</th>"
      "<th>cohort mean ± SD</th><th>z</th></tr>\n";
  for (std::size_t f = 0; f < features::kFeatureCount; ++f) {
    double sum = 0;
    int count = 0;
    for (int i : t.rows)
      if (const auto& v = context.rows[static_cast<std::size_t>(i)].values[f]) sum += *v, ++count;
    const double m = count ? sum / count : NAN;
    const double zf = (count && stats.sd[f] > 0) ? (m - stats.mean[f]) / stats.sd[f] : NAN;
    labels.emplace_back(features::kFeatureColumns[f].name);
    z.push_back(zf);
    table += fmt::format("<tr><td class=\"l\">{}</td><td>{}</td><td>{} ± {}</td><td>{}</td></tr>\n",
                         features::kFeatureColumns[f].name, num(count ? std::optional<double>(m) : std::nullopt),
                         num(stats.mean[f]), num(stats.sd[f]), num(zf));
  }
  return image(diverging_bars_png(fmt::format("{}: features against the cohort (z)", t.subject_id), labels, z, 3.0),
               "features vs cohort " + t.subject_id) +
         "<details><summary>feature table</summary>" + table + "</table></details>\n";
}

// Every trial of the trainee: the outcome beside the score; a tube not known to be in the trachea is marked.
std::string trial_table(const TraineeSummary& t, const TraineeContext& context) {
  std::string h =
      "<table class=\"trials\"><tr><th class=\"l\">trial</th><th>score</th><th class=\"l\">outcome</th>"
      "<th class=\"l\">explanation</th></tr>\n";
  for (int i : t.rows) {
    const scoring::TrialScore& s = context.analysis.scores[static_cast<std::size_t>(i)];
    const bool marked = !scoring::in_trachea(s.outcome);
    const std::string outcome = s.outcome ? std::string(scoring::outcome_text(s.outcome)) : "unknown";
    h += fmt::format(
        "<tr{}><td class=\"l\">{}</td><td{}>{}</td><td class=\"l{}\">{}</td><td class=\"l\">{}</td></tr>\n",
        marked ? " class=\"not-trachea\"" : "", escape(s.trial_id), marked ? " class=\"flag\"" : "",
        s.scored ? std::to_string(s.predicted_score) : "NA", marked ? " flag" : "",
        marked ? escape(outcome) + (s.outcome ? ": tube not in the trachea" : ": tube not known to be in the trachea")
               : escape(outcome),
        escape(s.explanation));
  }
  return h + "</table>\n";
}

// Every trial of the cohort in one table: trainee, outcome, score, the category probabilities and each rater's
// rating, so a director can check any score against its probabilities and the raters.
std::string all_trials(const scoring::ScoringModel& model, const CohortAnalysis& analysis) {
  std::string h = fmt::format("<h2>Trials</h2>\n<details><summary>all {} trials</summary>\n", analysis.scores.size());
  h += "<table id=\"all-trials\"><tr><th class=\"l\">trial</th><th class=\"l\">trainee</th><th class=\"l\">outcome</th>"
       "<th>score</th>";
  for (int level : model.level_scores) h += fmt::format("<th>p({})</th>", level);
  for (const std::string& rater : analysis.raters) h += fmt::format("<th>{}</th>", escape(rater));
  h += "</tr>\n";
  for (const scoring::TrialScore& s : analysis.scores) {
    const bool marked = !scoring::in_trachea(s.outcome);
    h += fmt::format("<tr{}><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l{}\">{}</td><td>{}</td>",
                     marked ? " class=\"not-trachea\"" : "", escape(s.trial_id), escape(s.subject_id),
                     marked ? " flag" : "",
                     s.outcome ? escape(std::string(scoring::outcome_text(s.outcome))) : "unknown",
                     s.scored ? std::to_string(s.predicted_score) : "NA");
    for (std::size_t l = 0; l < model.level_scores.size(); ++l)
      h += fmt::format("<td>{}</td>", s.scored ? fmt::format("{:.2f}", s.probabilities[l]) : "NA");
    const auto rated = analysis.ratings.find(s.trial_id);
    for (const std::string& rater : analysis.raters) {
      const bool has = rated != analysis.ratings.end() && rated->second.contains(rater);
      h += fmt::format("<td>{}</td>", has ? std::to_string(rated->second.at(rater)) : "");
    }
    h += "</tr>\n";
  }
  return h + "</table></details>\n";
}

std::string rendered_view_links(const TraineeSummary& t, const std::vector<features::FeatureRow>& rows) {
  std::string views;
  for (int i : t.rows)
    for (const fs::path& v : rendered_views(rows[static_cast<std::size_t>(i)].source))
      views += fmt::format("<li>{}: <a href=\"{}\">{}</a></li>", escape(rows[static_cast<std::size_t>(i)].trial_id),
                           escape(fs::absolute(v).string()), escape(v.filename().string()));
  return views.empty() ? std::string() : "<p>Rendered views:</p><ul>" + views + "</ul>\n";
}

// Per trainee: learning curve and features against the cohort.
std::string trainees(const TraineeContext& context) {
  std::string h = "<h2>Trainees</h2>\n";
  for (const auto& t : context.analysis.trainees) {
    h += fmt::format("<div class=\"trainee\" id=\"trainee-{0}\"><h3>{0}</h3>\n", escape(t.subject_id));
    h += learning_curve(t, context);
    h += trial_table(t, context);
    h += features_against_cohort(t, context);
    h += rendered_view_links(t, context.rows);
    h += "</div>\n";
  }
  return h;
}

std::string flagged_trials(const CohortAnalysis& analysis) {
  std::string h = "<h2>Flagged trials</h2>\n";
  if (analysis.flags.empty()) return h + "<p>None.</p>\n";
  h += "<table id=\"flags\"><tr><th class=\"l\">trial</th><th class=\"l\">trainee</th><th class=\"l\">flag</th>"
       "<th class=\"l\">detail</th></tr>\n";
  for (const auto& f : analysis.flags)
    h += fmt::format(
        "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l flag\">{}</td><td "
        "class=\"l\">{}</td></tr>\n",
        escape(f.trial_id), escape(f.subject_id), escape(f.kind), escape(f.detail));
  return h + "</table>\n";
}

std::string warnings(const CohortAnalysis& analysis) {
  if (analysis.warnings.empty()) return {};
  std::string h = "<h2>Warnings</h2>\n<ul id=\"warnings\">\n";
  for (const std::string& w : analysis.warnings) h += fmt::format("<li class=\"flag\">{}</li>\n", escape(w));
  return h + "</ul>\n";
}

std::string rater_agreement(const CohortAnalysis& analysis) {
  std::string h = "<h2>Rater agreement</h2>\n";
  if (analysis.rated_trials == 0) return h + "<p>No ratings given.</p>\n";
  if (analysis.agreement.empty()) return h + "<p>No rating matches a trial of this cohort.</p>\n";
  h += fmt::format(
      "<p class=\"small\">Each statistic over the trials both sides rated (items); below {} items it is marked "
      "\"few items\" and says little.</p>\n",
      kMinimumAgreementItems);
  h += "<table id=\"agreement\"><tr><th class=\"l\">statistic</th><th class=\"l\">raters</th><th>items</th>"
       "<th>value</th><th class=\"l\">caution</th></tr>\n";
  for (const auto& a : analysis.agreement)
    h += fmt::format(
        "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td class=\"l flag\">{}</td></tr>\n",
        escape(a.statistic), escape(a.raters), a.items, a.value ? num(a.value) : escape("NA (" + a.note + ")"),
        a.items < kMinimumAgreementItems ? "few items" : "");
  return h + "</table>\n";
}

std::string conditions(const CohortAnalysis& analysis, const CohortOptions& options) {
  if (!analysis.comparison || !options.compare) return {};
  const CompareOptions& c = *options.compare;
  std::string h =
      fmt::format("<h2>Conditions: {} = {} vs {}</h2>\n", escape(c.by), escape(c.level_a), escape(c.level_b));
  h += fmt::format(
      "<p class=\"small\">Mean ± SD over trials; p: two-sided bootstrap paired mean test over subjects (per-subject "
      "means), {} resamples, seed {} + feature index; below {} paired subjects p is marked \"few subjects\" and is not "
      "to be trusted.</p>\n",
      c.resamples, c.seed, kMinimumComparedSubjects);
  h += fmt::format(
      "<table id=\"compare\"><tr><th class=\"l\">feature</th><th>{}</th><th>{}</th><th>subjects</th>"
      "<th>p</th><th class=\"l\">caution</th></tr>\n",
      escape(c.level_a), escape(c.level_b));
  for (const auto& r : *analysis.comparison)
    h += fmt::format(
        "<tr><td class=\"l\">{}</td><td>{} ± {}</td><td>{} ± {}</td><td>{}</td><td>{}</td><td class=\"l "
        "flag\">{}</td></tr>\n",
        escape(r.feature), num(r.mean_a), num(r.sd_a), num(r.mean_b), num(r.sd_b), r.paired_subjects,
        r.p ? (*r.p < 0.001 ? std::string("&lt;0.001") : fmt::format("{:.3f}", *r.p)) : "NA",
        r.paired_subjects < kMinimumComparedSubjects ? "few subjects" : "");
  return h + "</table>\n";
}

// Marks the page once every chart has decoded (read by the headless-browser test; harmless elsewhere).
constexpr const char* kImagesLoadedScript =
    "<script>window.addEventListener('load',function(){var ok=Array.prototype.every.call(document.images,"
    "function(i){return i.complete&&i.naturalWidth>0;});document.body.setAttribute('data-images-ok',ok?'true':"
    "'false');});</script>\n";
}  // namespace

std::string html_report(const std::vector<features::FeatureRow>& rows, const scoring::ScoringModel& model,
                        const CohortAnalysis& analysis, const CohortOptions& options) {
  std::string h = header(rows, model, analysis, options);
  h += warnings(analysis);
  h += overview(analysis);
  h += score_distribution(model, analysis);
  h += all_trials(model, analysis);
  h += trainees(TraineeContext{rows, model, analysis, cohort_feature_stats(rows)});
  h += flagged_trials(analysis);
  h += rater_agreement(analysis);
  h += conditions(analysis, options);
  h += kImagesLoadedScript;
  h += "</body></html>\n";
  return h;
}
}  // namespace eti::cohort
