// eti score: applies a scoring model to a features CSV: predicted score, category probabilities, each term's
// contribution to the linear predictor, an explanation, and warnings for features outside the training range. The
// outcome stands beside each score, and every scored trial whose tube is not known to be in the trachea is named on
// stderr (the model does not see the outcome).
#include <fmt/format.h>

#include <iostream>

#include "eti/common/atomic_file.hpp"
#include "eti/scoring/score.hpp"
#include "json_summary.hpp"
#include "registry.hpp"

namespace {
struct ScoreOptions {
  std::string model, features, output;
  bool quiet = false;
  bool json = false;
};

// Outcome null when unknown; score and linear predictor null when the trial is not scored.
nlohmann::ordered_json score_json(const ScoreOptions& o, const eti::scoring::ScoringModel& model,
                                  const std::vector<eti::scoring::TrialScore>& scores) {
  nlohmann::ordered_json trials = nlohmann::ordered_json::array();
  int scored = 0;
  for (const eti::scoring::TrialScore& s : scores) {
    scored += s.scored;
    nlohmann::ordered_json probabilities = nlohmann::ordered_json::object();
    for (std::size_t k = 0; k < s.probabilities.size() && k < model.level_scores.size(); ++k)
      probabilities[std::to_string(model.level_scores[k])] = eti::cli::number_or_null(s.probabilities[k]);
    trials.push_back(
        {{"trial_id", s.trial_id},
         {"subject_id", s.subject_id},
         {"outcome",
          s.outcome ? nlohmann::ordered_json(eti::scoring::outcome_text(s.outcome)) : nlohmann::ordered_json()},
         {"scored", s.scored},
         {"score", s.scored ? nlohmann::ordered_json(s.predicted_score) : nlohmann::ordered_json()},
         {"probabilities", s.scored ? probabilities : nlohmann::ordered_json::object()},
         {"linear_predictor", s.scored ? nlohmann::ordered_json(s.linear_predictor) : nlohmann::ordered_json()},
         {"explanation", s.explanation},
         {"warnings", s.warnings}});
  }
  const bool to_file = !o.output.empty() && o.output != "-";
  return {{"model_path", o.model},
          {"features_path", o.features},
          {"output_path", to_file ? nlohmann::ordered_json(o.output) : nlohmann::ordered_json()},
          {"levels", model.level_scores},
          {"trials", scores.size()},
          {"scored", scored},
          {"scores", trials}};
}

// One line per scored trial whose tube is not known to be in the trachea, then their count.
void warn_outcomes(const std::vector<eti::scoring::TrialScore>& scores) {
  int not_in_trachea = 0;
  for (const eti::scoring::TrialScore& s : scores) {
    if (!s.scored || eti::scoring::in_trachea(s.outcome)) continue;
    ++not_in_trachea;
    std::cerr << fmt::format("eti: warning: trial '{}' scored {}: {}\n", s.trial_id, s.predicted_score,
                             eti::scoring::outcome_caveat(s.outcome));
  }
  if (not_in_trachea > 0)
    std::cerr << fmt::format(
        "eti: warning: {} scored trial(s) with the tube not known to be in the trachea; their scores do not see "
        "the outcome\n",
        not_in_trachea);
}

void run_score(const ScoreOptions& o) {
  using namespace eti::scoring;
  const ScoringModel model = load_model(o.model);
  const FeatureTable table = read_feature_table(eti::read_csv_file(o.features), model_feature_names(model));
  if (!model.features_version.empty() && !table.features_version.empty() &&
      model.features_version.substr(0, model.features_version.find('.')) !=
          table.features_version.substr(0, table.features_version.find('.')))
    throw eti::Error(fmt::format("{}: features_version {} does not match the model's {}", o.features,
                                 table.features_version, model.features_version));
  const std::vector<TrialScore> scores = score_trials(model, table);
  int unscored = 0, out_of_range = 0;
  for (const TrialScore& s : scores) {
    if (!s.scored)
      ++unscored;
    else if (!s.warnings.empty())
      ++out_of_range;
  }
  const std::string csv = scores_to_csv(model, scores);
  const bool to_file = !o.output.empty() && o.output != "-";
  if (to_file)
    eti::write_text_atomically(o.output, csv);
  else if (!o.json)
    std::cout << csv;
  if (o.json) eti::cli::print_json(score_json(o, model, scores));
  if (!o.quiet) {
    int shown = 0;
    for (const TrialScore& s : scores)
      for (std::size_t k = 0; k < s.warnings.size() && shown < 10; ++k, ++shown)
        std::cerr << fmt::format("eti: warning: trial '{}': {}\n", s.trial_id, s.warnings[k]);
    if (out_of_range + unscored > 0)
      std::cerr << fmt::format(
          "eti: warning: {} trial(s) with features outside the training range, {} not scored (NA)\n", out_of_range,
          unscored);
    warn_outcomes(scores);
    if (to_file && !o.json) std::cerr << fmt::format("scored {} trial(s) -> {}\n", scores.size(), o.output);
  }
}

const eti::cli::Registration registration("score", [](CLI::App& root) {
  auto o = std::make_shared<ScoreOptions>();
  CLI::App* c = root.add_subcommand("score", "Score trials with a fitted model (probabilities and explanations)");
  c->add_option("--model", o->model, "model JSON (eti fit output or models/seed-table-6.2.json)")->required();
  c->add_option("features", o->features, "features CSV")->required();
  c->add_option("-o,--output", o->output, "scores CSV (default: stdout)");
  c->add_flag("-q,--quiet", o->quiet, "no warnings on stderr");
  eti::cli::add_json_flag(*c, o->json)
      ->description(
          "print the scores as one JSON object on stdout instead of the CSV (which -o still writes; keys: "
          "data-schema/cli-summaries-v1.json)");
  c->callback([o] { run_score(*o); });
});
}  // namespace
