// eti demo: the main job end to end on a built-in scene, printing what it wrote.
// Today: example trial log -> validation. Each stage that lands (recording, replay verification, rendering,
// features, scoring) joins this pipeline.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>

#include "eti/common/error.hpp"
#include "eti/recorder/example_log.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "registry.hpp"

namespace {
struct DemoOptions {
  std::string output_dir = "out/demo";
  std::string scene = "term-default";
  std::uint64_t seed = 1;
  double skill = 0.7;
};

void run_demo(const DemoOptions& options) {
  namespace fs = std::filesystem;
  fs::create_directories(options.output_dir);
  const std::string scene_text = eti::schema::load_scene_text(options.scene);
  const auto scene = eti::schema::parse_scene(scene_text, options.scene);
  std::cout << fmt::format("eti demo: scene '{}' ({})\n", scene.name, scene.description);

  const fs::path log_path = fs::path(options.output_dir) / "trial.h5";
  eti::recorder::ExampleTrial trial;
  trial.scene_text = scene_text;
  trial.seed = options.seed;
  trial.skill = options.skill;
  trial.condition = scene.patient_preset;
  eti::recorder::write_example_log(log_path, trial);
  std::cout << fmt::format(
      "  1. trial log     {}  (example trial from analytic curves: the simulator-driven\n"
      "                     recorder replaces this stage when it lands)\n",
      log_path.string());

  const auto report = eti::schema::validate_trial_log(log_path);
  if (!report.ok()) {
    for (const auto& issue : report.issues) std::cerr << log_path.string() << ": " << issue.message << "\n";
    throw eti::Error("demo: the trial log does not validate");
  }
  std::cout << fmt::format("  2. validated     schema {}, {} frames, {} issue(s)\n", report.schema_version,
                           report.frame_count, report.issues.size());
}

const eti::cli::Registration registration("demo", [](CLI::App& root) {
  auto options = std::make_shared<DemoOptions>();
  CLI::App* command = root.add_subcommand("demo", "Run the main job end to end on a built-in scene");
  command->add_option("-o,--output", options->output_dir, "output folder")->capture_default_str();
  command->add_option("--scene", options->scene, "built-in scene name or scene .json")->capture_default_str();
  command->add_option("--seed", options->seed, "random seed")->capture_default_str();
  command->add_option("--skill", options->skill, "operator skill, 0 (novice) .. 1 (expert)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  command->callback([options] { run_demo(*options); });
});
}  // namespace
