// eti record --scene S --input (synthetic:PRESET|FILE.csv|igtl://HOST:PORT|interactive) --seed N --subject ID -o
// trial.h5
// `--input interactive` opens a window with the live simulation and its guidance overlays; the keyboard drives the
// instruments and the hand controller (keys: recorder/interactive_input.hpp, replay/INTERACTIVE.md).
#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <future>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include "eti/airway/scene.hpp"
#include "eti/common/atomic_file.hpp"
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
  double fps = 60;
  std::string trace_shown;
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

using Clock = std::chrono::steady_clock;
constexpr double kKeySampleRate_hz = 250.0;  // the keyboard, on a thread of its own
constexpr int kRenderNice = 4;               // the window thread's nice value above the simulation's

double seconds_between(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

// The view keys the keyboard's sampling thread read, for the window thread (the view is drawn there).
struct SampledViewKeys {
  std::mutex mutex;
  std::vector<int> keys;
  bool on = false;  // the window samples the keyboard on a thread of its own
};

// A keyboard read, posted to the source stamped with the time it was read (view keys kept for the window thread).
void post_keys(const eti::render::KeySample& sample, bool held_from_state, eti::recorder::InteractiveSource& source,
               SampledViewKeys& view_keys, std::vector<int>& last_held) {
  using Event = eti::recorder::InteractiveEvent;
  for (int key : sample.pressed) {
    if (eti::render::LiveView::is_view_key(key)) {
      const std::lock_guard lock(view_keys.mutex);
      view_keys.keys.push_back(key);
      continue;
    }
    if (!held_from_state && eti::recorder::is_held_key(key)) continue;  // counted as held below
    source.post({Event::Kind::press, sample.read_at, key, {}, 0, 0});
  }
  if (sample.held != last_held) source.post({Event::Kind::held, sample.read_at, 0, sample.held, 0, 0});
  last_held = sample.held;
}

// The window's inputs since the last read (the keyboard's unless a thread samples it), posted to the source stamped
// with the time they were read; view keys (layout, overlays, camera) go to the view. True when the view changed.
bool post_inputs(eti::render::LiveWindow& window, eti::render::LiveView& view, eti::recorder::InteractiveSource& source,
                 SampledViewKeys& view_keys, std::vector<int>& last_held) {
  using Event = eti::recorder::InteractiveEvent;
  eti::render::KeySample sample;
  sample.pressed = window.pressed_keys(1);  // pumps the window's events, waiting at most 1 ms
  sample.read_at = Clock::now();
  if (!view_keys.on) {
    sample.held = window.held_keys();
    std::sort(sample.held.begin(), sample.held.end());
    post_keys(sample, window.reads_keyboard_state(), source, view_keys, last_held);
  } else {
    for (int key : sample.pressed) source.post({Event::Kind::press, sample.read_at, key, {}, 0, 0});  // Esc
  }
  bool view_changed = false;
  {
    const std::lock_guard lock(view_keys.mutex);
    for (int key : view_keys.keys) view_changed = view.handle_key(key) || view_changed;
    view_keys.keys.clear();
  }
  const eti::render::MouseMotion mouse = window.mouse_motion();
  if (mouse.left_dx_px != 0 || mouse.left_dy_px != 0)
    source.post({Event::Kind::drag, sample.read_at, 0, {}, mouse.left_dx_px, mouse.left_dy_px});
  if (mouse.right_dx_px != 0 || mouse.right_dy_px != 0)
    source.post({Event::Kind::turn, sample.read_at, 0, {}, mouse.right_dx_px, mouse.right_dy_px});
  if (mouse.wheel_notches != 0) source.post({Event::Kind::wheel, sample.read_at, 0, {}, mouse.wheel_notches, 0});
  return view_changed;
}

// One line per frame shown (--trace-shown, read by `eti bench live`): when it was shown (s on the steady clock),
// its trial time, the two instruments' positions, and the ms composing (render + overlays) and showing it took.
std::string trace_line(double shown_s, const eti::render::LiveFrame& frame, double compose_ms, double show_ms) {
  auto position = [](const std::optional<eti::geometry::Pose>& pose) {
    return pose ? fmt::format("{:.9f} {:.9f} {:.9f}", pose->position.x(), pose->position.y(), pose->position.z())
                : std::string("nan nan nan");
  };
  return fmt::format("{:.6f} {:.6f} {} {} {:.2f} {:.2f}\n", shown_s, frame.time_s, position(frame.laryngoscope),
                     position(frame.ett), compose_ms, show_ms);
}

// What the window thread has shown: for the status lines, the trace and the summary.
struct Shown {
  Clock::time_point start = Clock::now(), last{};
  std::int64_t count = 0;
  std::string trace;  // --trace-shown
};

// The status under the guidance: a pause, the active instrument, trial time against the wall (the time paused left
// out) and the frames shown a second.
std::vector<std::string> status_lines(const eti::render::PublishedFrame& published,
                                      const eti::recorder::InteractiveSource& source, const Shown& shown) {
  const double wall_s = seconds_between(shown.start, Clock::now()) - source.paused_s();
  const double trial_s = published.frame.time_s;
  std::vector<std::string> lines;
  if (source.paused()) lines.push_back("PAUSED: P resumes the trial clock");
  lines.push_back(fmt::format("active: {}", published.scope_active ? "laryngoscope" : "ETT"));
  lines.push_back(fmt::format("{:.2f}x real time, shown {:.1f} fps", wall_s > 0 ? trial_s / wall_s : 0.0,
                              wall_s > 0 ? shown.count / wall_s : 0.0));
  return lines;
}

// Composes the newest frame with `status`, shows it, and traces it (`trace`: --trace-shown).
void show_frame(eti::render::LiveWindow& window, eti::render::LiveView& view, const std::vector<std::string>& status,
                const eti::render::LiveFrame& frame, bool trace, Shown& shown) {
  const auto compose_start = Clock::now();
  const eti::render::ShownFrame composed = view.compose(status);
  const auto show_start = Clock::now();
  window.show(composed);
  shown.last = Clock::now();
  if (trace)
    shown.trace +=
        trace_line(std::chrono::duration<double>(shown.last.time_since_epoch()).count(), frame,
                   1e3 * seconds_between(compose_start, show_start), 1e3 * seconds_between(show_start, shown.last));
  ++shown.count;
}

// The simulation thread: once let go, records the trial, publishing each finished frame to the mailbox; closes it at
// the end (also on an error, which is kept for the window thread to rethrow). Started before the window thread lowers
// its own priority, so the physics keeps the scheduler's priority of the command.
struct SimulationThread {
  eti::render::FrameMailbox mailbox;
  eti::recorder::RecordResult result;
  std::exception_ptr error;
  std::thread thread;
  std::promise<bool> go;  // true: record; false: end without recording (the window failed)

  void start(const Options& options, eti::recorder::Simulation& simulation, eti::recorder::InteractiveSource& source,
             eti::recorder::RecordOptions record) {
    thread = std::thread(
        [this, &options, &simulation, &source, record = std::move(record), go_ahead = go.get_future()]() mutable {
          if (!go_ahead.get()) {
            mailbox.close();
            return;
          }
          const LiveProbes probes(simulation);
          record.on_frame = [&](const eti::recorder::FrameRecord& frame, const eti::recorder::Simulation& sim) {
            mailbox.publish(live_frame(frame, probes), sim.state(), frame.tick,
                            source.motion().active() == eti::recorder::InteractiveInstrument::laryngoscope);
          };
          try {
            result = eti::recorder::record_trial(options.output, simulation, source, record);
          } catch (...) {
            error = std::current_exception();
          }
          mailbox.close();
        });
  }
};

// --input interactive: the simulation records on a thread of its own (paced to the wall clock, --threads for the
// physics) and publishes every finished frame; this thread (the window's: HighGUI shows and pumps events here)
// renders the newest published frame with its own GL context at most `fps` times a second, and posts the window's
// inputs to the source stamped with the time they were read, so the log does not depend on how fast it draws.
eti::recorder::RecordResult record_interactive(const Options& options, const std::string& scene_text,
                                               eti::recorder::Simulation& simulation,
                                               eti::recorder::RecordOptions record) {
  const eti::airway::AirwayScene scene =
      eti::airway::build_airway_scene(eti::schema::parse_scene(scene_text, options.scene));
  const eti::recorder::OperatorScene operator_scene =
      eti::recorder::make_operator_scene(scene, eti::recorder::operator_preset("intermediate"));
  eti::recorder::InteractiveSource source(eti::recorder::interactive_start(operator_scene));
  SimulationThread sim;
  sim.start(options, simulation, source, std::move(record));
  struct Join {  // on any exit: the trial finished (Esc) and the simulation thread joined
    SimulationThread& sim;
    eti::recorder::InteractiveSource& source;
    bool let_go = false;
    ~Join() {
      if (!sim.thread.joinable()) return;
      if (!let_go) sim.go.set_value(false);
      source.post({eti::recorder::InteractiveEvent::Kind::press, Clock::now(), eti::recorder::kKeyEscape, {}, 0, 0});
      sim.thread.join();
    }
  } join{sim, source};
  // The drawing yields to the physics: this thread, and the GL and window threads it starts from here on, run at a
  // lower priority than the simulation's (a slow renderer then costs frames shown, not trial time).
  setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()),
              getpriority(PRIO_PROCESS, static_cast<id_t>(gettid())) + kRenderNice);
  const auto [width, height] = eti::render::parse_image_size(options.size);
  auto context = eti::render::create_offscreen_context(eti::render::parse_gl_backend(options.backend));
  eti::render::LiveView view(*context, scene_text, simulation.model().settings.frame_dt_s, simulation.probe_labels(),
                             width, height, help_lines(source.motion().rates()));
  SampledViewKeys view_keys;
  std::vector<int> sampled_held;  // the sampling thread's
  auto window = eti::render::make_live_window("eti record", options.max_minutes * 60.0);
  view_keys.on = window->sample_keys(
      [&](const eti::render::KeySample& keys) { post_keys(keys, true, source, view_keys, sampled_held); },
      kKeySampleRate_hz);
  sim.go.set_value(true);
  join.let_go = true;
  const auto min_interval =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options.fps));
  Shown shown;
  eti::render::PublishedFrame published;
  std::vector<int> last_held;
  bool due = false, paused = false;  // due: a frame or a view change not yet shown
  for (bool open = true; open;) {
    open = !sim.mailbox.closed();  // one more pass after the simulation ends: its last frame
    due = post_inputs(*window, view, source, view_keys, last_held) || due;
    if (sim.mailbox.take(published)) {
      view.push(published.frame, published.state);
      due = true;
    }
    due = due || paused != source.paused();
    paused = source.paused();
    if (!due || view.frame_count() == 0 || (Clock::now() - shown.last < min_interval && open)) continue;
    show_frame(*window, view, status_lines(published, source, shown), published.frame, !options.trace_shown.empty(),
               shown);
    due = false;
  }
  sim.thread.join();
  if (sim.error) std::rethrow_exception(sim.error);
  const eti::recorder::RecordResult& result = sim.result;
  const double wall_s = seconds_between(shown.start, Clock::now()) - source.paused_s();
  view.set_outcome(std::string(eti::schema::name(result.outcome.result)));
  window->show(view.compose(
      {"trial finished: " + std::string(eti::schema::name(result.outcome.result)), "written " + result.path.string()}));
  window->pressed_keys(1000);  // the outcome stays on screen a moment
  if (!options.trace_shown.empty()) eti::write_text_atomically(options.trace_shown, shown.trace);
  (options.json ? std::cerr : std::cout) << fmt::format(
      "interactive: {} frames shown in {:.2f} s wall ({:.1f} fps){}, trial {:.2f} s ({:.2f}x real time)\n", shown.count,
      wall_s, wall_s > 0 ? shown.count / wall_s : 0.0,
      source.paused_s() > 0 ? fmt::format(" besides {:.2f} s paused", source.paused_s()) : std::string(),
      result.outcome.end_time_s, wall_s > 0 ? result.outcome.end_time_s / wall_s : 0.0);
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
  command->add_option("--trace-shown", options->trace_shown,
                      "interactive: write a line per frame shown (steady-clock s, trial s, blade and tube "
                      "positions m, compose and show ms) to this file (eti bench live reads it)");
  command->add_option("--fps", options->fps, "interactive: draw the window at most this often (frames a second)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 240.0));
  command->add_option("--max-minutes", options->max_minutes, "interactive: close the window after this long")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0.01, 10000, "min"));
  command->callback([options] { run(*options); });
});
}  // namespace
