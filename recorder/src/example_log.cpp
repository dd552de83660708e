#include "eti/recorder/example_log.hpp"

#include <fmt/chrono.h>
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/common/version.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log_writer.hpp"

namespace eti::recorder {
namespace {
using schema::EventKind;
using schema::Probe;
using schema::TrialLogWriter;
constexpr double kPi = std::numbers::pi;

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// One laryngoscopy attempt: blade in the mouth over [start, end].
struct Attempt {
  double start_s;
  double end_s;
};

// A whole dataset of rows at once (the example is written offline, not streamed).
template <class T>
void put(TrialLogWriter& writer, const std::string& path, const std::vector<T>& rows) {
  writer.append_rows(writer.declare(path), std::span<const T>(rows));
}
template <class T>
void put(TrialLogWriter& writer, Probe probe, const std::vector<T>& rows) {
  writer.append_rows(writer.declare(probe), std::span<const T>(rows));
}

void write_events(TrialLogWriter& writer, const std::vector<std::tuple<double, EventKind, double>>& events,
                  double dt_s) {
  std::vector<double> time, value;
  std::vector<std::int64_t> tick;
  std::vector<std::int32_t> kind;
  for (const auto& [t, k, v] : events) {
    time.push_back(t);
    tick.push_back(static_cast<std::int64_t>(std::floor(t / dt_s)));
    kind.push_back(code(k));
    value.push_back(v);
  }
  put(writer, "events/time_s", time);
  put(writer, "events/tick", tick);
  put(writer, "events/kind", kind);
  put(writer, "events/value", value);
}

schema::Attributes meta_attributes(const ExampleTrial& trial, const schema::SceneDescription& scene) {
  const auto now = std::chrono::floor<std::chrono::seconds>(std::chrono::system_clock::now());
  return {{"trial_id", trial.trial_id},
          {"subject_id", trial.subject_id},
          {"session_id", trial.session_id},
          {"condition", trial.condition},
          {"tool_version", std::string(tool_version())},
          {"git_hash", std::string(git_hash())},
          {"build_flags", std::string(build_flags())},
          {"start_utc", fmt::format("{:%Y-%m-%dT%H:%M:%SZ}", now)},
          {"seed", static_cast<std::int64_t>(trial.seed)},
          {"dt_s", trial.dt_s},
          {"substeps", std::int64_t{scene.solver.substeps}},
          {"iterations", std::int64_t{scene.solver.iterations}},
          {"threads", std::int64_t{1}},
          {"input_source", std::string("example:analytic")},
          {"scene_name", scene.name}};
}

// The trial's timeline: a novice needs a second attempt and more time; an expert one quick attempt.
struct Timeline {
  double end_s = 0.0;
  std::vector<Attempt> attempts;
  double ett_insert_s = 0.0, ett_placed_s = 0.0;
  double head_angle_rad = 0.0, rocking_deg = 0.0;
};

Timeline plan_timeline(double end_s, double skill) {
  Timeline plan;
  plan.end_s = end_s;
  const double first_start = 1.5;
  if (skill < 0.5) {
    plan.attempts.push_back({first_start, first_start + 0.3 * end_s});
    plan.attempts.push_back({plan.attempts[0].end_s + 2.0, end_s - 2.0});
  } else {
    plan.attempts.push_back({first_start, end_s - 2.0});
  }
  const Attempt& last = plan.attempts.back();
  plan.ett_insert_s = last.start_s + 0.55 * (last.end_s - last.start_s);
  plan.ett_placed_s = plan.ett_insert_s + 0.25 * (last.end_s - plan.ett_insert_s);
  plan.head_angle_rad = (12.0 + 10.0 * skill) * kPi / 180.0;
  plan.rocking_deg = 1.0 + 4.0 * (1.0 - skill);
  return plan;
}

// Every frame's values, in the log's layout (vectors row-major).
struct ExampleFrames {
  explicit ExampleFrames(std::size_t n)
      : tick(n),
        time(n),
        head(n),
        jaw(n),
        table(n, 0.0),
        depth(n),
        gum_force(n),
        gum_pen(n),
        pitch(n),
        yaw(n),
        roll(n),
        glottic(n),
        ett_pos(3 * n),
        ett_vel(3 * n),
        blade_pos(3 * n),
        blade_quat(4 * n),
        in_mouth(n),
        ett_in_mouth(n),
        in_airway(n),
        in_esophagus(n, 0),
        on_epiglottis(n),
        hash(n) {}
  std::vector<std::int64_t> tick;
  std::vector<double> time, head, jaw, table;
  std::vector<double> depth, gum_force, gum_pen, pitch, yaw, roll, glottic, ett_pos, ett_vel, blade_pos, blade_quat;
  std::vector<std::uint8_t> in_mouth, ett_in_mouth, in_airway, in_esophagus, on_epiglottis;
  std::vector<std::uint64_t> hash;
};

// The blade's probes of frame i while an attempt is under way (`u` through it).
// One noise source for the whole trial: the distribution keeps the second of each pair it draws.
struct Noise {
  explicit Noise(std::uint64_t seed) : rng(seed) {}
  double operator()() { return normal(rng); }
  std::mt19937_64 rng;
  std::normal_distribution<double> normal{0.0, 1.0};
};

void fill_blade(ExampleFrames& f, std::size_t i, double t, double u, double skill, double rocking_deg, Noise& noise) {
  const double reach = smoothstep(u / 0.3) * (1.0 - smoothstep((u - 0.9) / 0.1));
  f.depth[i] = (0.045 + 0.02 * reach) * (u < 0.97 ? 1.0 : 0.5) * std::min(1.0, u / 0.05);
  f.gum_pen[i] = std::max(0.0, 0.0015 * reach * (1.0 - skill) * (1 + 0.3 * std::sin(2.3 * t)));
  f.gum_force[i] = std::max(0.0, (0.5 + 4.0 * (1.0 - skill)) * reach * (1 + 0.2 * std::sin(1.7 * t)) + 0.05 * noise());
  f.pitch[i] = (25.0 + rocking_deg * std::sin(2 * kPi * 0.35 * t) + 0.3 * noise()) * kPi / 180.0 * reach;
  f.yaw[i] = (rocking_deg * 0.8 * std::sin(2 * kPi * 0.27 * t + 1.0) + 0.3 * noise()) * kPi / 180.0 * reach;
  f.roll[i] = 0.02 * std::sin(0.5 * t);
  f.glottic[i] = std::clamp(reach * (0.45 + 0.45 * skill + 0.08 * std::sin(0.9 * t)), 0.0, 1.0);
  f.on_epiglottis[i] = reach > 0.5 ? 1 : 0;
}

ExampleFrames make_frames(std::size_t frame_count, const Timeline& plan, const ExampleTrial& trial, double skill) {
  Noise noise(trial.seed);
  ExampleFrames f(frame_count);
  std::uint64_t running_hash = 0xcbf29ce484222325ULL ^ trial.seed;
  const Attempt& last = plan.attempts.back();
  for (std::size_t i = 0; i < frame_count; ++i) {
    const double t = (i + 1) * trial.dt_s;
    f.tick[i] = static_cast<std::int64_t>(i);
    f.time[i] = t;
    f.head[i] = plan.head_angle_rad * smoothstep(t / 1.0);
    f.jaw[i] = (20.0 * kPi / 180.0) * smoothstep((t - 0.5) / 1.0);
    const Attempt* active = nullptr;
    for (const Attempt& a : plan.attempts)
      if (t >= a.start_s && t <= a.end_s) active = &a;
    f.in_mouth[i] = active != nullptr;
    if (active != nullptr)
      fill_blade(f, i, t, (t - active->start_s) / (active->end_s - active->start_s), skill, plan.rocking_deg, noise);
    const double ett_u = (t - plan.ett_insert_s) / (plan.ett_placed_s - plan.ett_insert_s);
    f.ett_in_mouth[i] = t >= plan.ett_insert_s && t <= last.end_s;
    f.in_airway[i] = t >= plan.ett_placed_s;
    f.ett_vel[3 * i] = f.ett_in_mouth[i] && ett_u <= 1.0 ? 0.08 * std::sin(kPi * ett_u) : 0.0;
    f.ett_pos[3 * i] = 0.02 + 0.07 * smoothstep(ett_u);
    f.blade_pos[3 * i] = f.depth[i];
    f.blade_pos[3 * i + 2] = 0.01 * std::sin(f.pitch[i]);
    f.blade_quat[4 * i] = std::cos(f.pitch[i] / 2);
    f.blade_quat[4 * i + 2] = std::sin(f.pitch[i] / 2);
    // A stand-in for the simulator's state hash: a running FNV-style mix of the frame's values.
    running_hash = (running_hash ^ std::hash<double>{}(f.depth[i] + f.pitch[i])) * 0x100000001b3ULL;
    f.hash[i] = running_hash;
  }
  return f;
}

void write_frames(TrialLogWriter& writer, const ExampleFrames& f) {
  put(writer, "frames/tick", f.tick);
  put(writer, "frames/time_s", f.time);
  put(writer, "frames/state_hash", f.hash);
  put(writer, "frames/controls/head_angle_rad", f.head);
  put(writer, "frames/controls/jaw_angle_rad", f.jaw);
  put(writer, "frames/controls/table_angle_rad", f.table);
  put(writer, "frames/instruments/laryngoscope/kinematic_position_m", f.blade_pos);
  put(writer, "frames/instruments/laryngoscope/kinematic_orientation_wxyz", f.blade_quat);
  put(writer, Probe::blade_in_mouth, f.in_mouth);
  put(writer, Probe::gum_penetration_m, f.gum_pen);
  put(writer, Probe::gum_force_N, f.gum_force);
  put(writer, Probe::insertion_depth_m, f.depth);
  put(writer, Probe::blade_pitch_rad, f.pitch);
  put(writer, Probe::blade_yaw_rad, f.yaw);
  put(writer, Probe::blade_roll_rad, f.roll);
  put(writer, Probe::glottic_opening_frac, f.glottic);
  put(writer, Probe::ett_tip_position_m, f.ett_pos);
  put(writer, Probe::ett_tip_velocity_m_per_s, f.ett_vel);
  put(writer, Probe::ett_in_mouth, f.ett_in_mouth);
  put(writer, Probe::ett_in_airway, f.in_airway);
  put(writer, Probe::ett_in_esophagus, f.in_esophagus);
  put(writer, Probe::blade_on_epiglottis, f.on_epiglottis);
}

void write_timeline_events(TrialLogWriter& writer, const Timeline& plan, double dt_s) {
  std::vector<std::tuple<double, EventKind, double>> events = {{0.0, EventKind::trial_start, 0.0},
                                                               {0.5, EventKind::head_adjust, plan.head_angle_rad}};
  for (const Attempt& a : plan.attempts) {
    events.emplace_back(a.start_s, EventKind::blade_insertion, 0.0);
    if (&a == &plan.attempts.back()) {
      events.emplace_back(plan.ett_insert_s, EventKind::ett_insertion, 0.0);
      events.emplace_back(plan.ett_placed_s, EventKind::ett_placed, 0.0);
    }
    events.emplace_back(a.end_s, EventKind::blade_withdrawal, 0.0);
  }
  events.emplace_back(plan.end_s, EventKind::outcome, code(schema::Outcome::trachea));
  events.emplace_back(plan.end_s, EventKind::trial_end, 0.0);
  write_events(writer, events, dt_s);
}

void write_file(const std::filesystem::path& path, const ExampleTrial& trial) {
  const schema::SceneDescription scene = schema::parse_scene(trial.scene_text, "example scene");
  const double skill = std::clamp(trial.skill, 0.0, 1.0);
  const auto frame_count = static_cast<std::size_t>(std::llround(trial.duration_s / trial.dt_s));
  if (frame_count < 60) throw Error("example trial must last at least 60 frames");
  TrialLogWriter writer(path, meta_attributes(trial, scene), trial.scene_text);
  const Timeline plan = plan_timeline(frame_count * trial.dt_s, skill);
  write_frames(writer, make_frames(frame_count, plan, trial, skill));
  write_timeline_events(writer, plan, trial.dt_s);
  writer.finish({schema::Outcome::trachea, plan.end_s, plan.ett_placed_s});
}
}  // namespace

void write_example_log(const std::filesystem::path& path, const ExampleTrial& trial) {
  write_file_atomically(path, [&](const std::filesystem::path& temp_path) { write_file(temp_path, trial); });
}
}  // namespace eti::recorder
