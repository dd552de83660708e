// eti fit: the whole scoring pipeline (screening, collinearity, tree, candidate terms, forward selection,
// leave-one-subject-out CV) on a features CSV and a ratings CSV; writes the model JSON and, optionally, a report.
#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <sstream>

#include "eti/common/atomic_file.hpp"
#include "eti/features/plot.hpp"
#include "eti/scoring/dataset.hpp"
#include "eti/scoring/pipeline.hpp"
#include "eti/scoring/report.hpp"
#include "eti/scoring/score.hpp"
#include "json_summary.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace {
struct FitCommandOptions {
  std::string features, ratings, output, report, rater, covariance = "CR0", reference = "normal", missing = "error",
                                                        only;
  int scale = 0;
  bool allow_single = false;
  bool allow_empty = false;
  bool json = false;
  bool progress = false;
  eti::scoring::PipelineOptions pipeline;
};

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) items.push_back(item);
  return items;
}

void write_report(const FitCommandOptions& o, const eti::scoring::PipelineResult& result,
                  const eti::scoring::TrainingData& data, const eti::scoring::ScoringModel& model, bool model_written) {
  using namespace eti::scoring;
  const std::filesystem::path report_path(o.report);
  ReportInputs inputs{o.features, o.ratings, o.output, "", model_written};
  if (!result.kept.empty()) {
    const std::filesystem::path image = report_path.parent_path() / (report_path.stem().string() + "-tree.png");
    write_tree_png(result.tree, image);
    // The process ends soon: free cairo's and fontconfig's caches so leak checkers see only real leaks.
    eti::features::release_plot_caches();
    inputs.tree_image = image.filename().string();
  }
  eti::write_text_atomically(report_path, render_report(result, data, model, o.pipeline, inputs));
}

void print_warnings(const eti::scoring::PipelineResult& result, const eti::scoring::TrainingData& data) {
  for (const std::string& w : result.warnings) std::cerr << "eti: warning: " << w << "\n";
  for (std::size_t k = 0; k < result.models.size(); ++k) {
    const auto& failures = result.models[k].failed_folds;
    if (failures.empty()) continue;
    int trials = 0;
    for (const auto& f : failures) trials += f.trials;
    std::cerr << fmt::format(
        "eti: warning: model {} ({} terms): {} of {} LOSO folds failed, their {} trials count as wrong (first: "
        "subject {}: {})\n",
        k, result.models[k].terms.size(), failures.size(), data.subjects(), trials,
        data.subject_names[static_cast<std::size_t>(failures.front().subject)], failures.front().reason);
  }
}

nlohmann::ordered_json fit_json(const FitCommandOptions& o, const eti::scoring::TrainingData& data,
                                const eti::scoring::PipelineResult& result, const eti::scoring::ScoringModel& model) {
  using namespace eti::scoring;
  nlohmann::ordered_json terms = nlohmann::ordered_json::array();
  for (const ModelTerm& t : model.terms)
    terms.push_back({{"name", t.term.name()},
                     {"coefficient", t.coefficient.estimate},
                     {"se", eti::cli::number_or_null(t.coefficient.se.value_or(NAN))},
                     {"p", eti::cli::number_or_null(t.coefficient.p.value_or(NAN))}});
  nlohmann::ordered_json models = nlohmann::ordered_json::array();
  for (const CandidateModel& m : result.models)
    models.push_back({{"terms", m.terms.size()},
                      {"correct_trials", m.correct},
                      {"loso_accuracy", m.accuracy},
                      {"failed_folds", m.failed_folds.size()}});
  return {{"model_path", o.output},
          {"report_path", o.report.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(o.report)},
          {"trials", data.trials()},
          {"subjects", data.subjects()},
          {"scale", model.scale},
          {"categories", model.level_scores},
          {"kept_features", result.kept},
          {"candidate_terms", result.candidates.size()},
          {"cv_models", models},
          {"chosen_model", result.best},
          {"loso_accuracy", eti::cli::number_or_null(model.training.loocv_accuracy.value_or(NAN))},
          {"terms", terms},
          {"warnings", model.training.warnings}};
}

void print_summary(const FitCommandOptions& o, const eti::scoring::TrainingData& data,
                   const eti::scoring::PipelineResult& result, const eti::scoring::ScoringModel& model) {
  using namespace eti::scoring;
  if (!result.empty_reason.empty()) std::cerr << "eti: warning: intercept-only model: " << result.empty_reason << "\n";
  if (o.json) return eti::cli::print_json(fit_json(o, data, result, model));
  std::cout << fmt::format("{} trials, {} subjects; kept {} feature(s), {} candidate terms, {} model(s) in S\n",
                           data.trials(), data.subjects(), result.kept.size(), result.candidates.size(),
                           result.models.size());
  std::cout << fmt::format("chosen model: {} term(s), LOSO accuracy {:.1f} %\n", model.terms.size(),
                           100 * model.training.loocv_accuracy.value_or(0));
  for (const ModelTerm& t : model.terms)
    std::cout << fmt::format("  {:+.4g} (SE {:.3g}, p {:.3g})  {}\n", t.coefficient.estimate,
                             t.coefficient.se.value_or(0), t.coefficient.p.value_or(1), t.term.name());
  std::cout << "wrote " << o.output << (o.report.empty() ? "" : " and " + o.report) << "\n";
}

// One progress line per stage of the pipeline ("eti fit: selection step 2: 30/52 candidate terms ...").
eti::scoring::PipelineProgressSink progress_lines(bool forced) {
  auto line = std::make_shared<std::unique_ptr<eti::cli::Progress>>();
  return [line, forced](const eti::scoring::PipelineProgress& p) {
    if (p.done == 0 || !*line)
      *line = std::make_unique<eti::cli::Progress>("eti fit: " + p.stage, p.unit, p.total, forced);
    (*line)->update(p.done);
    if (p.done >= p.total) (*line)->finish();
  };
}

void run_fit(FitCommandOptions& o) {
  using namespace eti::scoring;
  TrainingOptions training;
  training.scale = o.scale;
  if (!o.rater.empty()) training.rater = o.rater;
  if (o.missing == "error")
    training.missing = MissingFeaturePolicy::error;
  else if (o.missing == "drop-trial")
    training.missing = MissingFeaturePolicy::drop_trial;
  else if (o.missing == "drop-feature")
    training.missing = MissingFeaturePolicy::drop_feature;
  else
    throw eti::Error(fmt::format("--missing must be error, drop-trial or drop-feature (got '{}')", o.missing));
  training.allow_single_trial_subjects = o.allow_single;
  if (!o.only.empty()) training.features = split_list(o.only);
  o.pipeline.covariance = parse_covariance(o.covariance);
  o.pipeline.reference = parse_reference(o.reference);
  if (!(o.pipeline.screening_alpha > 0 && o.pipeline.screening_alpha <= 1) ||
      !(o.pipeline.entry_alpha > 0 && o.pipeline.entry_alpha <= 1))
    throw eti::Error("--alpha and --entry-alpha must be in (0, 1]");
  if (!(o.pipeline.max_correlation > 0 && o.pipeline.max_correlation <= 1))
    throw eti::Error("--max-corr must be in (0, 1]");

  const TrainingData data = load_training_data(o.features, o.ratings, training);
  o.pipeline.progress = progress_lines(o.progress);
  const PipelineResult result = run_pipeline(data, o.pipeline);
  const ScoringModel model =
      model_from_pipeline(result, data, o.pipeline, training.rater.value_or(""),
                          fmt::format("eti fit --features {} --ratings {}", o.features, o.ratings));
  const bool refused = !result.empty_reason.empty() && !o.allow_empty;
  // Everything is computed before anything is written; each file is written atomically.
  if (!o.report.empty()) write_report(o, result, data, model, !refused);
  print_warnings(result, data);
  if (refused)
    throw eti::Error(fmt::format("{}; {} not written (--allow-empty writes the intercept-only model)",
                                 result.empty_reason, o.output));
  save_model(o.output, model);
  print_summary(o, data, result, model);
}

const eti::cli::Registration registration("fit", [](CLI::App& root) {
  auto o = std::make_shared<FitCommandOptions>();
  CLI::App* c = root.add_subcommand("fit", "Fit the interpretable ordinal scoring model (seed 3.9.2 / 6.1)");
  c->add_option("--features", o->features, "features CSV (one row per trial)")->required();
  c->add_option("--ratings", o->ratings, "ratings CSV (rater_id,trial_id,score,scale,...)")->required();
  c->add_option("--scale", o->scale, "number of points of the rating scale")->required()->check(CLI::Range(2, 9));
  c->add_option("-o,--output", o->output, "model JSON to write")->required();
  c->add_option("--report", o->report, "Markdown report to write (the tree picture goes beside it)");
  c->add_option("--rater", o->rater, "use this rater's scores (required when the file has several raters)");
  c->add_option("--tree-depth", o->pipeline.tree.max_depth, "tree: maximum depth")
      ->capture_default_str()
      ->check(CLI::Range(1, 30));
  c->add_option("--minsplit", o->pipeline.tree.minsplit, "tree: smallest node that is split")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000000));
  c->add_option("--minbucket", o->pipeline.tree.minbucket, "tree: smallest child")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  c->add_option("--cp", o->pipeline.tree.cp, "tree: complexity parameter")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0, 1, ""));
  c->add_option("--alpha", o->pipeline.screening_alpha, "marginal screening: keep when p <= alpha")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0, 1, ""));
  c->add_option("--entry-alpha", o->pipeline.entry_alpha, "forward selection: stop when the best p > this")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0, 1, ""));
  c->add_option("--max-corr", o->pipeline.max_correlation, "collinearity: drop when |r| > this")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0, 1, ""));
  c->add_option("--covariance", o->covariance, "sandwich: CR0 (default), CR1 or CR2")
      ->check(CLI::IsMember({"CR0", "CR1", "CR2"}, CLI::ignore_case))
      ->capture_default_str();
  c->add_option("--reference", o->reference,
                "Wald p-values: normal (default) or t (t with subjects-1 df; small-sample correction with CR1/CR2)")
      ->check(CLI::IsMember({"normal", "t"}, CLI::ignore_case))
      ->capture_default_str();
  c->add_option("--max-terms", o->pipeline.max_terms, "forward selection: at most this many terms (0: no limit)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  c->add_option("--tie-tolerance", o->pipeline.tie_tolerance, "CV prediction ties")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0, 1, ""));
  c->add_option("--only-features", o->only,
                "comma-separated feature columns to use (default: the 17 contract features)");
  c->add_option("--missing", o->missing, "NA features: error (default), drop-trial or drop-feature")
      ->capture_default_str();
  c->add_flag("--allow-single-trial-subjects", o->allow_single, "accept subjects with a single trial (warned)");
  c->add_flag("--allow-empty", o->allow_empty,
              "write the intercept-only model when no term is selected (otherwise exit 1 without a model)");
  c->add_flag("--progress", o->progress, "show progress on stderr also when it is not a terminal");
  eti::cli::add_json_flag(*c, o->json);
  c->callback([o] { run_fit(*o); });
});
}  // namespace
