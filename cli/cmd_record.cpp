// eti record --scene S --input (synthetic:PRESET|FILE.csv|igtl://HOST:PORT) --seed N --subject ID -o trial.h5
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/device_stream_csv.hpp"
#include "eti/recorder/igtl_source.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/schema/scene.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;

struct Options {
  std::string scene;
  std::string input;
  std::string output;
  std::string subject = "subject";
  std::string trial;
  std::string session = "session";
  std::string condition;
  std::string sensor_map;
  long long seed = 1;
  int threads = 1;
  double duration_s = 0;
};

std::string scene_text_for(const std::string& scene) {
  if (scene == "capsule-pusher") return eti::recorder::capsule_pusher_scene_text(8, 6, 4);
  return eti::schema::load_scene_text(scene);
}

std::unique_ptr<eti::recorder::InputSource> open_source(const Options& options, const std::string& scene_text,
                                                        bool test_scene) {
  const std::string& input = options.input;
  if (input.starts_with("igtl://")) {
    eti::recorder::IgtlOptions igtl;
    igtl.url = input;
    igtl.sensor_map = eti::recorder::parse_sensor_map(options.sensor_map);
    return eti::recorder::make_igtl_source(igtl);
  }
  if (input.starts_with("synthetic:")) {
    const std::string preset = input.substr(std::string("synthetic:").size());
    if (test_scene) {
      if (preset != "push")
        throw eti::Error(fmt::format("--input {}: the capsule-pusher scene has the synthetic input 'push'", input));
      return eti::recorder::capsule_pusher_source(options.duration_s > 0 ? options.duration_s : 5.0);
    }
    // The synthetic operator: a preset name or a JSON parameter file.
    const eti::recorder::OperatorSkill skill = preset.ends_with(".json")
                                                   ? eti::recorder::read_operator_parameters(preset)
                                                   : eti::recorder::operator_preset(preset);
    const eti::airway::AirwayScene scene =
        eti::airway::build_airway_scene(eti::schema::parse_scene(scene_text, options.scene));
    return std::make_unique<eti::recorder::SyntheticOperator>(eti::recorder::make_operator_scene(scene, skill), skill,
                                                              static_cast<std::uint64_t>(options.seed));
  }
  if (input.ends_with(".csv")) return eti::recorder::make_file_source(input);
  throw eti::Error(fmt::format("--input {}: expected synthetic:PRESET, FILE.csv or igtl://HOST:PORT", input));
}

void run(const Options& options) {
  const std::string scene_text = scene_text_for(options.scene);
  auto simulation = eti::recorder::make_simulation(scene_text);
  const bool test_scene = eti::recorder::is_capsule_pusher_scene(scene_text);
  auto source = open_source(options, scene_text, test_scene);
  eti::recorder::RecordOptions record;
  record.scene_text = scene_text;
  record.subject_id = options.subject;
  record.trial_id = options.trial.empty() ? fs::path(options.output).stem().string() : options.trial;
  record.session_id = options.session;
  record.condition = options.condition.empty() ? simulation->scene_name() : options.condition;
  record.seed = options.seed;
  record.threads = options.threads;
  if (options.duration_s > 0) record.max_duration_s = options.duration_s;
  const bool terminal = isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  if (terminal)
    record.on_flush = [start](std::int64_t frames, double time_s) {
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "\rrecording: frame %lld, t = %.2f s, %.2fx real time   ", static_cast<long long>(frames),
                   time_s, wall > 0 ? time_s / wall : 0.0);
      std::fflush(stderr);
    };
  const auto result = eti::recorder::record_trial(options.output, *simulation, *source, record);
  if (terminal) std::fprintf(stderr, "\n");
  std::cout << fmt::format("{}: {} frames ({:.2f} s), {} input samples, {} snapshots, outcome {}; {:.2f} s wall\n",
                           result.path.string(), result.frames, result.outcome.end_time_s, result.samples,
                           result.snapshots, result.outcome.result, result.wall_s);
  const std::string cost = simulation->cost_summary();
  if (!cost.empty()) std::cout << "  " << cost << "\n";
}

const eti::cli::Registration registration("record", [](CLI::App& root) {
  auto options = std::make_shared<Options>();
  CLI::App* command = root.add_subcommand("record", "Record a trial into a trial log (data-schema trial-log v1)");
  command->add_option("--scene", options->scene, "built-in scene name, scene .json file, or capsule-pusher")
      ->required();
  command->add_option("--input", options->input, "synthetic:PRESET | FILE.csv | igtl://HOST:PORT")->required();
  command->add_option("-o,--output", options->output, "trial log to write (never overwritten)")->required();
  command->add_option("--seed", options->seed, "random seed of the scene and synthetic operator");
  command->add_option("--subject", options->subject, "subject id");
  command->add_option("--trial", options->trial, "trial id (default: the output's name)");
  command->add_option("--session", options->session, "session id");
  command->add_option("--condition", options->condition, "condition label (default: the scene name)");
  command->add_option("--threads", options->threads, "simulation threads (results are identical at any count)")
      ->check(CLI::Range(1, 256));
  command->add_option("--duration", options->duration_s, "stop after this many seconds of trial time");
  command->add_option("--sensor-map", options->sensor_map,
                      "IGTL device names to sensors: DEVICE=SENSOR[,DEVICE=SENSOR...] (default: same names)");
  command->callback([options] { run(*options); });
});
}  // namespace
