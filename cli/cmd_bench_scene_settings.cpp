// eti bench scene-settings: the ETI scene's error against run time over solver settings (substeps x iterations), for
// choosing its defaults from data (issue #4, deliverable 3). Every setting runs the same scripted start of a trial
// (jaw opening and head elevation over the first second, then held; the ETT hanging from its connector under
// gravity) and is compared with a reference run at many substeps (the tube's strain shrinks towards it; its tip
// position does not separate the settings, being mostly the hanging swing of the first frames). The PBD parts (tissue
// and tongue clusters, seed semantics) stiffen with substeps x iterations by design, so their difference from the
// reference is a measure of how the setting changes the tissue, not an error to drive to zero.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iostream>
#include <memory>

#include "eti/airway/scene.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/schema/scene.hpp"
#include "registry.hpp"

namespace {
struct SolverSetting {
  int substeps = 0;
  int iterations = 0;
  int fluid_iterations = 0;  // 0: as many as `iterations`
};

// SUBSTEPSxITERATIONS, optionally fFLUID_ITERATIONS (e.g. 20x1f2: the fluid iterates twice per substep, the solids
// once).
SolverSetting parse_setting(const std::string& text) {
  const std::size_t x = text.find('x');
  const std::size_t f = text.find('f');
  SolverSetting s;
  const auto parse = [&](std::string_view part, int& out) {
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), out);
    if (ec != std::errc() || end != part.data() + part.size() || out < 1)
      throw eti::Error(
          fmt::format("solver setting '{}' is not SUBSTEPSxITERATIONS[fFLUID] with positive integers", text));
  };
  if (x == std::string::npos || (f != std::string::npos && f < x))
    throw eti::Error(fmt::format("solver setting '{}' is not SUBSTEPSxITERATIONS[fFLUID] (e.g. 20x1 or 20x1f2)", text));
  parse(std::string_view(text).substr(0, x), s.substeps);
  const std::size_t iterations_end = f == std::string::npos ? text.size() : f;
  parse(std::string_view(text).substr(x + 1, iterations_end - x - 1), s.iterations);
  if (f != std::string::npos) parse(std::string_view(text).substr(f + 1), s.fluid_iterations);
  return s;
}

struct Options {
  std::string scene = "term-coarse";
  std::vector<std::string> settings{"4x4", "8x2", "16x1", "20x1", "32x1"};
  std::string reference = "128x1";
  int frames = 300;
  int threads = 1;
  bool saliva = true;
  std::string out;  // markdown table (empty: none)
};

std::string load_average() {
  std::ifstream file("/proc/loadavg");
  std::string one_minute;
  file >> one_minute;
  return one_minute.empty() ? "unknown" : one_minute;
}

/// What one run leaves behind for comparison: positions of the compared particles at every checkpoint frame.
struct Run {
  std::vector<std::vector<Eigen::Vector3d>> soft_positions;  // tissue (free), tongue, epiglottis
  std::vector<Eigen::Vector3d> ett_tips;
  double ms_per_frame = 0.0;           // wall, from the engine's step timing
  double cpu_ms_per_frame = 0.0;       // process CPU time (all threads): steadier than wall time on a shared machine
  double max_ett_strain = 0.0;         // max |L / L0 - 1| of the tube's centre line, all frames
  int max_saliva_outside = 0;          // active saliva more than a lattice spacing outside the lumen, worst frame
  double max_fluid_compression = 0.0;  // max rho / rho0 - 1 over fluid particles, worst frame
  std::int64_t saliva_active = 0;      // at the end
  const char* status = "ok";
};

constexpr int kCheckpointEvery = 10;

double process_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

Run run_setting(const eti::schema::SceneDescription& base, SolverSetting setting, const Options& options) {
  eti::schema::SceneDescription description = base;
  // Saliva on, as `eti bench scene` runs it: the fluid is the part of the scene that prefers iterations.
  description.difficulty.saliva = options.saliva;
  description.solver.substeps = setting.substeps;
  description.solver.iterations = setting.iterations;
  eti::airway::AirwayScene scene = eti::airway::build_airway_scene(description);
  scene.model.settings.fluid_iterations = setting.fluid_iterations;  // not a scene-file key (yet)
  if (!scene.ett) throw eti::Error(fmt::format("scene '{}' has no ETT: nothing to compare the tube on", options.scene));
  const auto& bodies = scene.bodies;
  std::vector<std::uint8_t> pinned(static_cast<std::size_t>(scene.model.particle_count()), 0);
  for (const std::int32_t p : bodies.pinned_tissue) pinned[static_cast<std::size_t>(p)] = 1;
  std::vector<std::int32_t> soft;
  for (const auto* range : {&bodies.tissue, &bodies.tongue, &bodies.epiglottis})
    for (std::int32_t p = range->first; p < range->end(); ++p)
      if (!pinned[static_cast<std::size_t>(p)]) soft.push_back(p);
  // The tube's centre line: the centres of its rings of three particles, connector first.
  const auto ett_length_m = [&](const std::vector<Eigen::Vector3d>& positions) {
    double length = 0.0;
    const auto centre = [&](std::int32_t ring) {
      const std::size_t p = static_cast<std::size_t>(bodies.ett.first + 3 * ring);
      return Eigen::Vector3d((positions[p] + positions[p + 1] + positions[p + 2]) / 3.0);
    };
    for (std::int32_t r = 0; r + 1 < bodies.ett.count / 3; ++r) length += (centre(r + 1) - centre(r)).norm();
    return length;
  };
  const double ett_rest_length_m = ett_length_m(scene.model.rest_positions_m);

  eti::sim::State state = eti::sim::initial_state(scene.model);
  eti::sim::ExecutionOptions execution;
  execution.threads = options.threads;
  Run run;
  double total_ms = 0.0, total_cpu_ms = 0.0;
  int stepped = 0;
  for (int f = 1; f <= options.frames; ++f) {
    const double ramp = std::min(1.0, f / 60.0);
    eti::airway::Controls controls;
    controls.jaw_opening_rad = ramp * scene.limits.jaw_opening.max_rad;
    controls.head_elevation_rad = ramp * 0.5 * scene.limits.head_elevation.max_rad;
    const eti::sim::StepInputs inputs = eti::airway::make_step_inputs(scene, state, controls, {});
    const double cpu_before_ms = process_cpu_ms();
    eti::sim::step(scene.model, state, inputs, execution);
    total_cpu_ms += process_cpu_ms() - cpu_before_ms;
    if (!state.ok()) {
      run.status = eti::sim::status_name(state.status);
      break;
    }
    total_ms += state.timing.total_ms;
    ++stepped;
    run.max_ett_strain =
        std::max(run.max_ett_strain, std::abs(ett_length_m(state.positions_m) / ett_rest_length_m - 1));
    run.max_fluid_compression = std::max(run.max_fluid_compression, state.residuals.fluid_max_compression);
    const eti::sim::Pose& head = state.frame_poses[static_cast<std::size_t>(scene.frames.head)];
    int outside = 0;
    for (std::int32_t i = bodies.saliva.first; i < bodies.saliva.end(); ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (!state.particle_active[k]) continue;
      // The lumen is built in the head's rest frame for the mouth and the table's for the rest (as the scene's
      // saliva test judges it).
      const double d = std::min(scene.anatomy.lumen_signed_distance(head.inverse_apply(state.positions_m[k])),
                                scene.anatomy.lumen_signed_distance(state.positions_m[k]));
      if (d > scene.anatomy.parameters.particle_spacing_m) ++outside;
    }
    run.max_saliva_outside = std::max(run.max_saliva_outside, outside);
    if (f % kCheckpointEvery == 0) {
      std::vector<Eigen::Vector3d> positions;
      positions.reserve(soft.size());
      for (const std::int32_t p : soft) positions.push_back(state.positions_m[static_cast<std::size_t>(p)]);
      run.soft_positions.push_back(std::move(positions));
      run.ett_tips.push_back(eti::airway::ett_tip(scene, state));
    }
  }
  run.ms_per_frame = total_ms / std::max(1, stepped);
  run.cpu_ms_per_frame = total_cpu_ms / std::max(1, stepped);
  for (const auto& counters : state.emitter_counters) run.saliva_active += counters.active;
  return run;
}

struct Comparison {
  double ett_tip_max_mm = 0.0, ett_tip_final_mm = 0.0, soft_rms_max_mm = 0.0, soft_rms_final_mm = 0.0;
};

Comparison compare(const Run& run, const Run& reference) {
  Comparison c;
  const std::size_t n = std::min(run.ett_tips.size(), reference.ett_tips.size());
  for (std::size_t i = 0; i < n; ++i) {
    const double tip_mm = 1000.0 * (run.ett_tips[i] - reference.ett_tips[i]).norm();
    double sum_sq = 0.0;
    const auto& a = run.soft_positions[i];
    const auto& b = reference.soft_positions[i];
    for (std::size_t p = 0; p < a.size(); ++p) sum_sq += (a[p] - b[p]).squaredNorm();
    const double rms_mm = 1000.0 * std::sqrt(sum_sq / std::max<std::size_t>(1, a.size()));
    c.ett_tip_max_mm = std::max(c.ett_tip_max_mm, tip_mm);
    c.soft_rms_max_mm = std::max(c.soft_rms_max_mm, rms_mm);
    c.ett_tip_final_mm = tip_mm;
    c.soft_rms_final_mm = rms_mm;
  }
  if (n < reference.ett_tips.size()) c.ett_tip_max_mm = c.soft_rms_max_mm = NAN;  // the run failed early
  return c;
}

void bench(const Options& options) {
  const eti::schema::SceneDescription description =
      eti::schema::parse_scene(eti::schema::load_scene_text(options.scene), options.scene);
  const SolverSetting reference_setting = parse_setting(options.reference);
  std::vector<SolverSetting> settings;
  for (const std::string& text : options.settings) settings.push_back(parse_setting(text));
  std::cout << fmt::format(
      "{}: {} frames (jaw opens, head rises to half its range over 1 s, then held; ETT hangs from its connector), "
      "{} thread(s); reference {} (PBD clusters stiffen with substeps x iterations)\n",
      options.scene, options.frames, options.threads, options.reference);
  const Run reference = run_setting(description, reference_setting, options);
  if (std::string_view(reference.status) != "ok")
    throw eti::Error(
        fmt::format("the reference run {} failed ({}): nothing to compare with", options.reference, reference.status));
  std::cout << fmt::format("{:>8} {:>6} {:>9} {:>9} {:>8} {:>11} {:>11} {:>12} {:>12} {:>11} {:>7} {:>5} {:>9} {:>6}\n",
                           "setting", "sweeps", "ms/frame", "cpu ms", "x first", "ETT tip mm", "(final)", "soft RMS mm",
                           "(final)", "ETT strain", "saliva", "out", "PBF rho %", "status");
  std::vector<Run> runs;
  for (const SolverSetting& s : settings) runs.push_back(run_setting(description, s, options));
  const double baseline_ms = runs.empty() ? reference.cpu_ms_per_frame : runs.front().cpu_ms_per_frame;
  std::string markdown = fmt::format(
      "# The ETI scene's error against run time over solver settings\n\n"
      "`eti bench scene-settings --scene {} --frames {} --threads {} --reference {} --settings {}` (load {}).\n"
      "The jaw opens and the head rises to half its range over 1 s, then both hold; the ETT hangs from its "
      "connector; saliva {}. Distances are to the reference run (*) at many substeps; the PBD "
      "tissue and tongue clusters stiffen with substeps x iterations by design, so their distance measures how much "
      "a setting changes the tissue.\n\n"
      "| setting | sweeps | wall ms/frame | CPU ms/frame | CPU x first | ETT tip max mm | ETT tip final mm | soft RMS "
      "max mm | "
      "soft RMS final mm | ETT strain | saliva | saliva out | PBF compression % | status |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
      options.scene, options.frames, options.threads, options.reference, fmt::join(options.settings, " "),
      load_average(), options.saliva ? "on" : "off");
  const auto row = [&](const std::string& label, SolverSetting s, const Run& run, const Comparison& c) {
    std::cout << fmt::format(
        "{:>8} {:>6} {:>9.2f} {:>9.2f} {:>8.2f} {:>11.3f} {:>11.3f} {:>12.3f} {:>12.3f} {:>11.2e} {:>7} {:>5} {:>9.2f} "
        "{:>6}\n",
        label, s.substeps * s.iterations, run.ms_per_frame, run.cpu_ms_per_frame, run.cpu_ms_per_frame / baseline_ms,
        c.ett_tip_max_mm, c.ett_tip_final_mm, c.soft_rms_max_mm, c.soft_rms_final_mm, run.max_ett_strain,
        run.saliva_active, run.max_saliva_outside, 100.0 * run.max_fluid_compression, run.status);
    markdown += fmt::format(
        "| {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.2e} | {} | {} | {:.2f} | {} |\n",
        label, s.substeps * s.iterations, run.ms_per_frame, run.cpu_ms_per_frame, run.cpu_ms_per_frame / baseline_ms,
        c.ett_tip_max_mm, c.ett_tip_final_mm, c.soft_rms_max_mm, c.soft_rms_final_mm, run.max_ett_strain,
        run.saliva_active, run.max_saliva_outside, 100.0 * run.max_fluid_compression, run.status);
  };
  for (std::size_t i = 0; i < settings.size(); ++i)
    row(options.settings[i], settings[i], runs[i], compare(runs[i], reference));
  row(options.reference + "*", reference_setting, reference, Comparison{});
  std::cout << "ETT tip mm / soft RMS mm: max over checkpoints every " << kCheckpointEvery
            << " frames of the distance to the reference (* row); ETT strain: the worst |L/L0 - 1| "
               "of the tube's centre line, all frames; saliva: active at the end; out: most saliva particles more "
               "than a lattice spacing outside the lumen in any frame; PBF rho %: the worst fluid compression\n";
  if (!options.out.empty()) {
    markdown +=
        "\nETT tip / soft RMS: the largest distance to the reference over checkpoints every 10 frames (and at the "
        "end); ETT strain: the worst |L/L0 - 1| of the tube's centre line; saliva: active particles at the end; "
        "saliva out: the most saliva particles more than a lattice spacing outside the lumen in any frame; PBF "
        "compression: the worst rho/rho0 - 1 of any fluid particle in any frame.\n";
    eti::write_text_atomically(options.out, markdown);
    std::cout << "wrote " << options.out << "\n";
  }
}

const eti::cli::Registration registration("bench scene-settings", [](CLI::App& root) {
  CLI::App& group = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<Options>();
  CLI::App* command = group.add_subcommand(
      "scene-settings", "The ETI scene's error against run time over substeps x iterations (choose its defaults)");
  command->add_option("--scene", options->scene, "built-in scene name or path");
  command->add_option("--settings", options->settings,
                      "settings to compare, SUBSTEPSxITERATIONS[fFLUID_ITERATIONS] (e.g. 20x1f2)");
  command->add_option("--reference", options->reference, "the reference setting (many substeps)");
  command->add_option("--frames", options->frames, "frames per run")
      ->capture_default_str()
      ->check(CLI::Range(kCheckpointEvery, 100000));
  command->add_option("--threads", options->threads, "threads")->capture_default_str()->check(CLI::PositiveNumber);
  command->add_flag("!--no-saliva", options->saliva, "run without saliva");
  command->add_option("-o,--output", options->out, "also write the table as markdown (atomically)");
  command->callback([options] { bench(*options); });
});
}  // namespace
