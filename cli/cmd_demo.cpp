// eti demo: the main job end to end on a built-in scene, printing what it wrote:
// record a trial of the synthetic operator on the simulated airway -> verify its replay bit for bit -> validate the
// log -> features -> score with the shipped seed model. `--example` replaces the first two stages with an example
// log drawn from analytic curves (a fast, simulator-free path with a chosen skill).
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>

#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/features/features.hpp"
#include "eti/features/features_csv.hpp"
#include "eti/recorder/example_log.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/recorder/verify.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/scoring/dataset.hpp"
#include "eti/scoring/model.hpp"
#include "eti/scoring/score.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace {
struct DemoOptions {
  std::string output_dir = "out/demo";
  std::string scene = "term-default";
  std::uint64_t seed = 1;
  double skill = 0.7;
  std::string operator_preset = "expert";
  double duration_s = 0.0;  // 0: the whole procedure
  int threads = 2;
  bool example = false;
  bool progress = false;
};

void record_and_verify(const DemoOptions& options, const std::string& scene_text,
                       const eti::schema::SceneDescription& description, const std::filesystem::path& log_path) {
  namespace fs = std::filesystem;
  // The recorder never overwrites a log; the demo's folder is its own, so an earlier run's trial is replaced.
  fs::remove(log_path);
  fs::remove(fs::path(log_path.string() + ".partial"));
  const eti::recorder::OperatorSkill skill = eti::recorder::subject_skill(
      options.operator_preset.ends_with(".json") ? eti::recorder::read_operator_parameters(options.operator_preset)
                                                 : eti::recorder::operator_preset(options.operator_preset),
      options.seed);
  auto simulation = eti::recorder::make_simulation(scene_text);
  const eti::airway::AirwayScene scene = eti::airway::build_airway_scene(description);
  eti::recorder::SyntheticOperator source(eti::recorder::make_operator_scene(scene, skill), skill, options.seed);
  eti::recorder::RecordOptions record;
  record.scene_text = scene_text;
  record.trial_id = "demo";
  record.subject_id = "demo-subject";
  record.session_id = "demo";
  record.condition = description.name;
  record.seed = static_cast<std::int64_t>(options.seed);
  record.threads = options.threads;
  if (options.duration_s > 0) record.max_duration_s = options.duration_s;
  eti::cli::Progress recording("eti demo: record", "s of trial", options.duration_s, options.progress);
  record.on_flush = [&recording](std::int64_t, double time_s) { recording.update(time_s); };
  const auto recorded = eti::recorder::record_trial(log_path, *simulation, source, record);
  recording.finish();
  std::cout << fmt::format(
      "  1. recorded      {}  (synthetic:{} operator, {} frames = {:.2f} s of trial, {} input samples, "
      "{} snapshots; {:.1f} s wall)\n",
      log_path.string(), skill.preset, recorded.frames, recorded.outcome.end_time_s, recorded.samples,
      recorded.snapshots, recorded.wall_s);

  eti::recorder::VerifyOptions verify;
  verify.threads = options.threads;
  std::optional<eti::cli::Progress> frames;
  verify.progress = [&](std::int64_t done, std::int64_t total) {
    if (!frames) frames.emplace("eti demo: replay", "frames", static_cast<double>(total), options.progress);
    frames->update(static_cast<double>(done));
  };
  const auto verified = eti::recorder::verify_log(log_path, eti::recorder::make_simulation, verify);
  if (frames) frames->finish();
  if (!verified.identical) throw eti::Error("demo: replay differs from the recording: " + verified.message);
  std::cout << fmt::format("  2. replayed      bit-identical: {} frames re-simulated and checked ({:.1f} s wall)\n",
                           verified.frames_checked, verified.wall_s);
}

void run_demo(const DemoOptions& options) {
  namespace fs = std::filesystem;
  fs::create_directories(options.output_dir);
  const std::string scene_text = eti::schema::load_scene_text(options.scene);
  const auto scene = eti::schema::parse_scene(scene_text, options.scene);
  std::cout << fmt::format("eti demo: scene '{}' ({})\n", scene.name, scene.description);

  const fs::path log_path = fs::path(options.output_dir) / "trial.h5";
  if (options.example) {
    eti::recorder::ExampleTrial trial;
    trial.scene_text = scene_text;
    trial.seed = options.seed;
    trial.skill = options.skill;
    trial.condition = scene.patient_preset;
    eti::recorder::write_example_log(log_path, trial);
    std::cout << fmt::format("  1. trial log     {}  (example trial from analytic curves, skill {:.2f})\n",
                             log_path.string(), options.skill);
  } else {
    record_and_verify(options, scene_text, scene, log_path);
  }

  const auto report = eti::schema::validate_trial_log(log_path);
  if (!report.ok()) {
    for (const auto& issue : report.issues) std::cerr << log_path.string() << ": " << issue.message << "\n";
    throw eti::Error("demo: the trial log does not validate");
  }
  std::cout << fmt::format("  3. validated     schema {}, {} frames, {} issue(s)\n", report.schema_version,
                           report.frame_count, report.issues.size());

  const eti::features::FeatureRow row = eti::features::extract_features(log_path);
  if (!row.log_error.empty()) throw eti::Error("demo: features: " + row.log_error);
  const fs::path features_path = fs::path(options.output_dir) / "features.csv";
  eti::write_text_atomically(features_path, eti::features::features_csv({row}));
  auto value = [&](eti::features::Feature f) {
    return row[f].has_value() ? fmt::format("{:.3g}", *row[f]) : std::string("NA");
  };
  using eti::features::Feature;
  std::cout << fmt::format(
      "  4. features      {}  (v{}: time {} s, attempts {}, gum force max {} N, "
      "yaw rocking {} deg, glottic max {} %)\n",
      features_path.string(), row.features_version, value(Feature::trial_time_s), value(Feature::attempts),
      value(Feature::gum_force_max_N), value(Feature::yaw_rocking_deg), value(Feature::glottic_open_max_pct));

  const auto model =
      eti::scoring::model_from_json(eti::schema::embedded_text("seed-table-6.2.json"), "models/seed-table-6.2.json");
  const auto table =
      eti::scoring::read_feature_table(eti::read_csv_file(features_path), eti::scoring::model_feature_names(model));
  const auto scores = eti::scoring::score_trials(model, table);
  const fs::path scores_path = fs::path(options.output_dir) / "scores.csv";
  eti::write_text_atomically(scores_path, eti::scoring::scores_to_csv(model, scores));
  const auto& score = scores.at(0);
  std::string probabilities;
  for (size_t i = 0; i < score.probabilities.size(); ++i)
    probabilities += fmt::format("{}P({})={:.3f}", i == 0 ? "" : " ", model.level_scores[i], score.probabilities[i]);
  std::cout << fmt::format("  5. scored        {}  (seed table 6.2 model: score {} of {}; {})\n", scores_path.string(),
                           score.scored ? std::to_string(score.predicted_score) : "NA", model.level_scores.back(),
                           probabilities);
  if (!score.explanation.empty()) std::cout << "                     " << score.explanation << "\n";
  for (const std::string& warning : score.warnings) std::cout << "                     warning: " << warning << "\n";
}

const eti::cli::Registration registration("demo", [](CLI::App& root) {
  auto options = std::make_shared<DemoOptions>();
  CLI::App* command = root.add_subcommand("demo", "Run the main job end to end on a built-in scene");
  command->add_option("-o,--output", options->output_dir, "output folder")->capture_default_str();
  command->add_option("--scene", options->scene, "built-in scene name or scene .json")->capture_default_str();
  command->add_option("--seed", options->seed, "random seed")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(0, std::numeric_limits<long long>::max()));
  command
      ->add_option("--operator", options->operator_preset,
                   "synthetic operator: novice, intermediate, expert or a parameter .json")
      ->capture_default_str();
  command->add_option("--duration", options->duration_s, "stop the recording after this many seconds (0: whole trial)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 600.0));
  eti::cli::add_threads_option(*command, options->threads, "simulation threads");
  command->add_flag("--example", options->example,
                    "use an example log drawn from analytic curves instead of recording (fast, no simulator)");
  command->add_flag("--progress", options->progress, "show progress on stderr also when it is not a terminal");
  command->add_option("--skill", options->skill, "skill of the --example log, 0 (novice) .. 1 (expert)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  command->callback([options] { run_demo(*options); });
});
}  // namespace
