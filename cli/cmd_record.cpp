// eti record --scene S --input (synthetic:PRESET|FILE.csv|igtl://HOST:PORT|interactive) --seed N --subject ID -o
// trial.h5
// `--input interactive` opens a window with the live simulation and its guidance overlays; the keyboard drives the
// instruments and the hand controller (keys: recorder/interactive_input.hpp, replay/INTERACTIVE.md).
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <thread>

#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/device_stream_csv.hpp"
#include "eti/recorder/igtl_source.hpp"
#include "eti/recorder/interactive_input.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/replay/display.hpp"
#include "eti/replay/live_view.hpp"
#include "eti/replay/render_trial.hpp"
#include "eti/schema/scene.hpp"
#include "json_summary.hpp"
#include "progress.hpp"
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
  // --input interactive
  std::string size = "800x560";
  std::string backend = "auto";
  double fps = 30;
  double max_minutes = 30;
  bool force = false;
  bool progress = false;
  bool json = false;
};

std::string scene_text_for(const std::string& scene) {
  if (scene == "capsule-pusher") return eti::recorder::capsule_pusher_scene_text(8, 6, 4);
  return eti::schema::load_scene_text(scene);
}

// --sensor-map: the entries given, and every sensor the scene reads that no entry names under its own name (the
// scene's laryngoscope and ETT trackers and the hand controller; the capsule-pusher's pusher).
std::map<std::string, std::string> sensor_map_for(const Options& options, const std::string& scene_text,
                                                  bool test_scene) {
  std::map<std::string, std::string> map = eti::recorder::parse_sensor_map(options.sensor_map);
  std::vector<std::string> sensors = {"pusher"};
  if (!test_scene) {
    const eti::schema::SceneDescription scene = eti::schema::parse_scene(scene_text, options.scene);
    sensors = {eti::recorder::kIgtlHandControllerSensor};
    if (scene.laryngoscope) sensors.push_back(scene.laryngoscope->sensor);
    if (scene.ett) sensors.push_back(scene.ett->sensor);
  }
  for (const std::string& sensor : sensors) {
    bool named = false;
    for (const auto& entry : map) named = named || entry.second == sensor;
    if (!named && !map.contains(sensor)) map[sensor] = sensor;
  }
  return map;
}

std::unique_ptr<eti::recorder::InputSource> open_source(const Options& options, const std::string& scene_text,
                                                        bool test_scene) {
  const std::string& input = options.input;
  if (input.starts_with("igtl://")) {
    eti::recorder::IgtlOptions igtl;
    igtl.url = input;
    igtl.sensor_map = sensor_map_for(options, scene_text, test_scene);
    try {
      return eti::recorder::make_igtl_source(igtl);
    } catch (const eti::Error& e) {
      std::cerr << "eti record: " << e.what() << "\n";
      throw eti::cli::ExitStatus{1};
    }
  }
  if (input.starts_with("synthetic:")) {
    const std::string preset = input.substr(std::string("synthetic:").size());
    if (test_scene) {
      if (preset != "push")
        throw eti::Error(fmt::format("--input {}: the capsule-pusher scene has the synthetic input 'push'", input));
      return eti::recorder::capsule_pusher_source(options.duration_s > 0 ? options.duration_s : 5.0);
    }
    // The synthetic operator: a preset name or a JSON parameter file, and the subject the seed draws around it.
    const eti::recorder::OperatorSkill skill =
        eti::recorder::subject_skill(preset.ends_with(".json") ? eti::recorder::read_operator_parameters(preset)
                                                               : eti::recorder::operator_preset(preset),
                                     static_cast<std::uint64_t>(options.seed));
    const eti::airway::AirwayScene scene =
        eti::airway::build_airway_scene(eti::schema::parse_scene(scene_text, options.scene));
    return std::make_unique<eti::recorder::SyntheticOperator>(eti::recorder::make_operator_scene(scene, skill), skill,
                                                              static_cast<std::uint64_t>(options.seed));
  }
  if (input.ends_with(".csv")) return eti::recorder::make_file_source(input);
  throw eti::Error(fmt::format("--input {}: expected synthetic:PRESET, FILE.csv or igtl://HOST:PORT", input));
}

// Finds a probe's index in the simulation's probe list (-1 when the scene has no such probe).
int probe_index(const eti::recorder::Simulation& simulation, const std::string& name) {
  const auto specs = simulation.probe_specs();
  for (size_t i = 0; i < specs.size(); ++i)
    if (specs[i].name == name) return static_cast<int>(i);
  return -1;
}

// The probes the live overlays read, by index into the simulation's probe list.
struct LiveProbes {
  explicit LiveProbes(const eti::recorder::Simulation& simulation)
      : gum(probe_index(simulation, "gum_force_N")),
        opening(probe_index(simulation, "glottic_opening_frac")),
        depth(probe_index(simulation, "insertion_depth_m")),
        tip(probe_index(simulation, "blade_tip_position_m")),
        hit(probe_index(simulation, "sightline_hit_m")),
        label(probe_index(simulation, "sightline_label")),
        airway(probe_index(simulation, "ett_in_airway")),
        esophagus(probe_index(simulation, "ett_in_esophagus")),
        instruments(simulation.instruments()) {}
  int gum, opening, depth, tip, hit, label, airway, esophagus;
  std::vector<eti::recorder::InstrumentSpec> instruments;
};

// What the live view shows of a recorded frame.
eti::render::LiveFrame live_frame(const eti::recorder::FrameRecord& record, const LiveProbes& probes) {
  auto scalar = [&](int index) {
    return index >= 0 ? record.probes[index].at(0) : std::numeric_limits<double>::quiet_NaN();
  };
  auto point = [&](int index) {
    if (index < 0) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()).eval();
    const auto& v = record.probes[index];
    return Eigen::Vector3d(v.at(0), v.at(1), v.at(2));
  };
  eti::render::LiveFrame frame;
  frame.time_s = record.time_s;
  if (record.controls_rad) frame.controls_rad = *record.controls_rad;
  for (size_t i = 0; i < probes.instruments.size() && i < record.instruments.size(); ++i) {
    if (probes.instruments[i].name == "laryngoscope") frame.laryngoscope = record.instruments[i].kinematic;
    if (probes.instruments[i].name == "ett") frame.ett = record.instruments[i].kinematic;
  }
  frame.gum_force_N = scalar(probes.gum);
  frame.glottic_opening_frac = scalar(probes.opening);
  frame.insertion_depth_m = scalar(probes.depth);
  frame.blade_tip_m = point(probes.tip);
  frame.sightline_hit_m = point(probes.hit);
  frame.sightline_label = probes.label >= 0 ? static_cast<int>(scalar(probes.label)) : -1;
  for (const auto& event : record.events) frame.events.push_back({record.time_s, event.kind, event.value});
  if (scalar(probes.airway) == 1.0) frame.outcome = "trachea";
  if (scalar(probes.esophagus) == 1.0) frame.outcome = "esophagus";
  return frame;
}

std::vector<std::string> help_lines(const eti::recorder::InteractiveRates& rates) {
  std::vector<std::string> lines = {"Keys (hold to move the active instrument):"};
  for (const auto& help : eti::recorder::interactive_key_help(rates))
    lines.push_back(fmt::format("{:<12} {}", help.keys, help.action));
  return lines;
}

// --input interactive: the record loop with the live window. Every frame: push the frame to the view, read the
// keyboard and the mouse into the source (presses, the held keys, drags and wheel), and draw at most `fps` times a
// second.
eti::recorder::RecordResult record_interactive(const Options& options, const std::string& scene_text,
                                               eti::recorder::Simulation& simulation,
                                               eti::recorder::RecordOptions record) {
  const eti::airway::AirwayScene scene =
      eti::airway::build_airway_scene(eti::schema::parse_scene(scene_text, options.scene));
  const eti::recorder::OperatorScene operator_scene =
      eti::recorder::make_operator_scene(scene, eti::recorder::operator_preset("intermediate"));
  eti::recorder::InteractiveSource source(eti::recorder::interactive_start(operator_scene));
  const auto [width, height] = eti::render::parse_image_size(options.size);
  auto context = eti::render::create_offscreen_context(eti::render::parse_gl_backend(options.backend));
  eti::render::LiveView view(*context, scene_text, simulation.model().settings.frame_dt_s, simulation.probe_labels(),
                             width, height, help_lines(source.motion().rates()));
  auto window = eti::render::make_live_window("eti record", options.max_minutes * 60.0);
  const LiveProbes probes(simulation);
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::optional<Clock::time_point> last_shown;
  std::int64_t shown_count = 0;
  const auto min_interval =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options.fps));
  Clock::duration last_draw{};
  record.on_frame = [&](const eti::recorder::FrameRecord& frame, const eti::recorder::Simulation& sim) {
    view.push(live_frame(frame, probes), sim.state());
    for (int key : window->pressed_keys(1)) {
      if (view.handle_key(key)) continue;
      if (!window->reads_keyboard_state() && eti::recorder::is_held_key(key)) continue;  // counted as held below
      source.press(key);
    }
    const std::vector<int> held = window->held_keys();
    source.set_held_keys(held);
    const eti::render::MouseMotion mouse = window->mouse_motion();
    source.drag(mouse.left_dx_px, mouse.left_dy_px, false);
    source.drag(mouse.right_dx_px, mouse.right_dy_px, true);
    source.wheel(mouse.wheel_notches);
    // Draw when due: at most `fps` a second, and spending at most a quarter of the wall time on drawing, so a slow
    // renderer leaves the simulation three quarters of the machine (trial time then runs near real time).
    const auto now = Clock::now();
    if (!last_shown || now - *last_shown >= std::max<Clock::duration>(min_interval, 3 * last_draw)) {
      const double wall_s = std::chrono::duration<double>(now - start).count();
      const bool scope = source.motion().active() == eti::recorder::InteractiveInstrument::laryngoscope;
      window->show(view.compose(
          {fmt::format("active: {}", scope ? "laryngoscope" : "ETT"),
           fmt::format("trial {:.2f} s, {:.2f}x real time", frame.time_s, wall_s > 0 ? frame.time_s / wall_s : 0.0),
           fmt::format("shown {:.1f} fps", wall_s > 0 ? shown_count / wall_s : 0.0)}));
      last_shown = now;
      last_draw = Clock::now() - now;
      ++shown_count;
    }
  };
  const eti::recorder::RecordResult result = eti::recorder::record_trial(options.output, simulation, source, record);
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  view.set_outcome(std::string(eti::schema::name(result.outcome.result)));
  window->show(view.compose(
      {"trial finished: " + std::string(eti::schema::name(result.outcome.result)), "written " + result.path.string()}));
  window->pressed_keys(1000);  // the outcome stays on screen a moment
  (options.json ? std::cerr : std::cout) << fmt::format(
      "interactive: {} frames shown in {:.2f} s wall ({:.1f} fps), trial {:.2f} s ({:.2f}x real time)\n", shown_count,
      wall_s, wall_s > 0 ? shown_count / wall_s : 0.0, result.outcome.end_time_s,
      wall_s > 0 ? result.outcome.end_time_s / wall_s : 0.0);
  return result;
}

void print_record_json(const Options& options, const eti::recorder::RecordResult& result,
                       const eti::recorder::Simulation& simulation, bool live) {
  const double trial_s = result.outcome.end_time_s;
  eti::cli::print_json(
      {{"log_path", result.path.string()},
       {"trial_id", options.trial.empty() ? fs::path(options.output).stem().string() : options.trial},
       {"scene", simulation.scene_name()},
       {"input", options.input},
       {"seed", options.seed},
       {"frames", result.frames},
       {"duration_s", trial_s},
       {"input_samples", result.samples},
       {"snapshots", result.snapshots},
       {"outcome", std::string(eti::schema::name(result.outcome.result))},
       {"wall_s", result.wall_s},
       {"real_time_factor", eti::cli::number_or_null(trial_s / result.wall_s)},
       {"max_realtime_lag_s", live ? nlohmann::ordered_json(result.max_realtime_lag_s) : nlohmann::ordered_json()},
       {"log_bytes", fs::file_size(result.path)}});
}

void run(const Options& options) {
  if (options.output.empty()) throw CLI::ValidationError("-o,--output", "the trial log needs a file name");
  if (options.input == "interactive")
    eti::render::require_display("eti record --input interactive",
                                 "without one, record with --input synthetic:novice|intermediate|expert, a device "
                                 "stream FILE.csv or trackers at igtl://HOST:PORT");
  const std::string scene_text = scene_text_for(options.scene);
  auto simulation = eti::recorder::make_simulation(scene_text);
  const double dt_s = simulation->model().settings.frame_dt_s;
  if (options.duration_s > 0 && options.duration_s < dt_s)
    throw CLI::ValidationError(
        "--duration", fmt::format("{:g} s is shorter than one frame of the scene ({:g} s)", options.duration_s, dt_s));
  const bool test_scene = eti::recorder::is_capsule_pusher_scene(scene_text);
  const bool interactive = options.input == "interactive";
  if (interactive && test_scene) throw eti::Error("--input interactive needs an airway scene, not capsule-pusher");
  std::unique_ptr<eti::recorder::InputSource> source;
  if (!interactive) source = open_source(options, scene_text, test_scene);
  eti::recorder::RecordOptions record;
  record.scene_text = scene_text;
  record.subject_id = options.subject;
  record.trial_id = options.trial.empty() ? fs::path(options.output).stem().string() : options.trial;
  record.session_id = options.session;
  record.condition = options.condition.empty() ? simulation->scene_name() : options.condition;
  record.seed = options.seed;
  record.threads = options.threads;
  record.move_aside_abandoned_partial = options.force;
  if (options.duration_s > 0) record.max_duration_s = options.duration_s;
  const bool terminal = isatty(STDERR_FILENO) != 0 && !interactive;
  record.on_notice = [terminal](const std::string& line) {
    std::fprintf(stderr, "%seti record: %s\n", terminal ? "\r" : "", line.c_str());  // over the progress line
    std::fflush(stderr);
  };
  eti::cli::Progress progress("eti record", "s of trial", options.duration_s, options.progress && !interactive);
  if (!interactive) record.on_flush = [&progress](std::int64_t, double time_s) { progress.update(time_s); };
  const auto result = interactive ? record_interactive(options, scene_text, *simulation, record)
                                  : eti::recorder::record_trial(options.output, *simulation, *source, record);
  progress.finish();
  if (options.json) return print_record_json(options, result, *simulation, source && source->clock_s());
  std::cout << fmt::format("{}: {} frames ({:.2f} s), {} input samples, {} snapshots, outcome {}; {:.2f} s wall\n",
                           result.path.string(), result.frames, result.outcome.end_time_s, result.samples,
                           result.snapshots, eti::schema::name(result.outcome.result), result.wall_s);
  if (source && source->clock_s())
    std::cout << fmt::format("  real time: frames started at most {:.3f} s behind (frames/realtime_lag_s)\n",
                             result.max_realtime_lag_s);
  const std::string cost = simulation->cost_summary();
  if (!cost.empty()) std::cout << "  " << cost << "\n";
}

const eti::cli::Registration registration("record", [](CLI::App& root) {
  auto options = std::make_shared<Options>();
  CLI::App* command = root.add_subcommand("record", "Record a trial into a trial log (data-schema trial-log v1)");
  command->add_option("--scene", options->scene, "built-in scene name, scene .json file, or capsule-pusher")
      ->required();
  command
      ->add_option("--input", options->input,
                   "synthetic:PRESET | FILE.csv | igtl://HOST:PORT | interactive (a window; keys drive the "
                   "instruments, see replay/INTERACTIVE.md)")
      ->required();
  command->add_option("-o,--output", options->output, "trial log to write (never overwritten)")->required();
  command->add_option("--seed", options->seed, "random seed of the scene and synthetic operator")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(0, std::numeric_limits<long long>::max()));
  command->add_option("--subject", options->subject, "subject id");
  command->add_option("--trial", options->trial, "trial id (default: the output's name)");
  command->add_option("--session", options->session, "session id");
  command->add_option("--condition", options->condition, "condition label (default: the scene name)");
  eti::cli::add_threads_option(*command, options->threads, "simulation threads");
  command
      ->add_option("--duration", options->duration_s,
                   "stop after this many seconds of trial time (without it: when the trial ends)")
      ->check(eti::cli::finite_in(0.0, 86'400.0, "s"));
  command->add_flag("--progress", options->progress, "show progress on stderr also when it is not a terminal");
  eti::cli::add_json_flag(*command, options->json);
  command->add_flag("--force", options->force,
                    "move an interrupted recording's .partial aside (kept as .partial.N) instead of refusing");
  command->add_option("--sensor-map", options->sensor_map,
                      "igtl://: OpenIGTLink device names to sensors, DEVICE=SENSOR[,DEVICE=SENSOR...]; a sensor the "
                      "scene reads that no entry names comes from the device of its own name (default: "
                      "scope_tracker, ett_tracker and hand_controller in the airway scenes). Trackers read "
                      "TRANSFORM or POSITION messages, the sensor hand_controller SENSOR messages (head, jaw, table "
                      "stick, suction trigger). Each sample is simulated in the frame its time stamp falls in; a "
                      "simulation behind real time says so (frames/realtime_lag_s). At a disconnect the samples "
                      "received are simulated, then the trial ends (outcome aborted). The haptic force and proxy pose "
                      "go back to the server at the haptic loop's rate. Messages: data-schema/igtl-v1.md");
  command->add_option("--size", options->size, "interactive: the view's WxH (a key panel is added at its right)")
      ->capture_default_str();
  command->add_option("--gl", options->backend, "interactive: auto | osmesa | egl")->capture_default_str();
  command->add_option("--fps", options->fps, "interactive: draw the window at most this often")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 240.0));
  command->add_option("--max-minutes", options->max_minutes, "interactive: close the window after this long")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0.01, 10000, "min"));
  command->callback([options] { run(*options); });
});
}  // namespace
