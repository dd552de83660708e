#include "eti/bench/stability.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <thread>

#include "eti/bench/chain.hpp"
#include "eti/bench/fluid.hpp"
#include "eti/bench/precision.hpp"
#include "eti/bench/problem.hpp"
#include "eti/bench/run.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/geometry/triangle_mesh.hpp"
#include "eti/sim/builder.hpp"
#include "eti/sim/step.hpp"

namespace eti::bench {
using namespace eti::sim;
namespace geo = eti::geometry;

namespace {
struct Outcome {
  SolverStatus status = SolverStatus::ok;
  std::string failure;
  bool finite = true;
  double max_speed = 0.0;
  int frames_run = 0;
};

/// Steps with the given per-frame inputs, tracking the largest speed; stops at the first engine failure.
Outcome run(const Model& model, State& state, int frames, const std::function<StepInputs(int)>& inputs = {}) {
  Outcome out;
  for (int f = 0; f < frames; ++f) {
    const StepInputs in = inputs ? inputs(f) : StepInputs{};
    if (step(model, state, in) != SolverStatus::ok) {
      out.status = state.status;
      out.failure = state.failure;
      break;
    }
    ++out.frames_run;
    for (const auto& v : state.velocities_m_per_s) out.max_speed = std::max(out.max_speed, v.norm());
  }
  for (const auto& p : state.positions_m) out.finite = out.finite && p.allFinite();
  return out;
}

/// Pass when the run stayed finite and below `speed_bound`, or when the engine stopped with a named status.
StabilityCase judge(std::string name, const Outcome& o, double speed_bound, const std::string& extra) {
  StabilityCase c;
  c.name = std::move(name);
  if (o.status != SolverStatus::ok) {
    c.passed = !o.failure.empty();
    c.figure =
        fmt::format("clear engine error after {} frames: {} ({})", o.frames_run, status_name(o.status), o.failure);
    return c;
  }
  c.passed = o.finite && o.max_speed < speed_bound;
  c.figure = fmt::format("{}; max speed {:.3g} m/s (bound {:g}){}", o.finite ? "finite" : "NON-FINITE", o.max_speed,
                         speed_bound, extra.empty() ? "" : "; " + extra);
  return c;
}

double max_c_over_l(const Model& model, const State& state) {
  double worst = 0.0;
  for (std::size_t c = 0; c < model.distances.size(); ++c)
    worst = std::max(worst, std::abs(state.residuals.distance_m[c]) / model.distances[c].rest_length_m);
  return worst;
}

StabilityCase stiff_chain(double compliance, int substeps) {
  ModelBuilder builder;
  builder.settings().substeps = substeps;
  std::int32_t previous = builder.add_particle({0, 0, 0}, 0.0);
  for (int i = 1; i <= 20; ++i) {
    const std::int32_t next = builder.add_particle({0.025 * i, 0, 0}, 0.005);
    builder.add_distance(previous, next, Stiffness::xpbd(compliance));
    previous = next;
  }
  const Model model = builder.build();
  State state = initial_state(model);
  const Outcome o = run(model, state, 60);
  StabilityCase c = judge(fmt::format("chain, compliance {:g}, {} substeps, double (engine)", compliance, substeps), o,
                          20.0, fmt::format("max abs(C)/L {:.2e}", max_c_over_l(model, state)));
  c.passed = c.passed && max_c_over_l(model, state) < 0.01;
  return c;
}

std::vector<StabilityCase> precision_cases() {
  std::vector<StabilityCase> cases;
  for (const double alpha : {0.0, 1e-12}) {
    const PrecisionResult d = chain_solver<double>(20, 1000, alpha, 30);
    const PrecisionResult f = chain_solver<float>(20, 1000, alpha, 30);
    StabilityCase cd{fmt::format("bench chain solver, compliance {:g}, 1000 substeps, double", alpha),
                     d.tension_error < 0.01 && d.fall_error < 1e-6,
                     fmt::format("top tension error {:.2e}, free-fall error {:.2e}", d.tension_error, d.fall_error),
                     false, ""};
    StabilityCase cf{fmt::format("bench chain solver, compliance {:g}, 1000 substeps, float", alpha),
                     f.tension_error < 0.01 && f.fall_error < 1e-6,
                     fmt::format("top tension error {:.2e}, free-fall error {:.2e} (g h^2 = {:.1e} m against a float "
                                 "spacing of {:.1e} m at 0.5 m)",
                                 f.tension_error, f.fall_error, 9.81 * std::pow(frame_dt_s / 1000, 2),
                                 std::nextafter(0.5f, 1.0f) - 0.5f),
                     true, "float: the reason the engine is double"};
    cases.push_back(cd);
    cases.push_back(cf);
  }
  return cases;
}

StabilityCase mass_ratio_chain(double ratio) {
  ChainSpec spec;
  spec.tip_mass_ratio = ratio;
  spec.compliance_m_per_N = 0.0;
  ModelBuilder builder;
  builder.settings().substeps = 4;
  std::int32_t previous = builder.add_particle({0, 0, 0}, 0.0);
  for (int i = 1; i <= spec.links; ++i) {
    const double mass = i == spec.links ? spec.particle_mass_kg * ratio : spec.particle_mass_kg;
    const std::int32_t next = builder.add_particle({spec.link_length_m * i, 0, 0}, mass);
    builder.add_distance(previous, next, Stiffness::rigid());
    previous = next;
  }
  const Model model = builder.build();
  State state = initial_state(model);
  const Outcome o = run(model, state, 120);
  // Free fall from 0.5 m gives 3.1 m/s; a stretched chain can whip faster, an explosion goes far beyond.
  return judge(fmt::format("chain 1:{:g} tip mass, rigid, 4 substeps", ratio), o, 30.0,
               fmt::format("max abs(C)/L {:.3g}", max_c_over_l(model, state)));
}

StabilityCase one_substep_at_30hz() {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 30.0;
  builder.settings().substeps = 1;
  ClothSpec spec;
  spec.nx = spec.ny = 16;
  spec.spacing_m = 0.02;
  spec.particle_mass_kg = 0.01;
  const ClothIndices cloth = add_cloth(builder, spec);
  builder.pin(cloth.first_particle);
  builder.pin(cloth.first_particle + spec.nx - 1);
  const Model model = builder.build();
  State state = initial_state(model);
  const Outcome o = run(model, state, 60);
  return judge("cloth 16x16, one substep at dt = 1/30 s", o, 20.0,
               fmt::format("max abs(C)/L {:.3g}", max_c_over_l(model, state)));
}

StabilityCase clamped_tube_stretched() {
  ModelBuilder builder;
  builder.settings().substeps = 8;
  const int links = 20;
  const double spacing = 0.025;
  std::vector<std::int32_t> ids;
  for (int i = 0; i <= links; ++i)
    ids.push_back(builder.add_particle({spacing * i, 0, 0}, i == 0 || i == links ? 0.0 : 0.005));
  for (int i = 0; i < links; ++i)  // rest length 1 % shorter: clamped at both ends, stretched 1 %
    builder.add_distance(ids[static_cast<std::size_t>(i)], ids[static_cast<std::size_t>(i) + 1], Stiffness::rigid(),
                         Stiffness::rigid(), spacing / 1.01);
  const Model model = builder.build();
  State state = initial_state(model);
  const Outcome o = run(model, state, 120);
  return judge("tube clamped at both ends, stretched 1 % (rigid links, 8 substeps)", o, 5.0,
               fmt::format("max abs(C)/L {:.4f} (1 % spread evenly: 0.0100)", max_c_over_l(model, state)));
}

StabilityCase cloth_pinned_beyond_rest() {
  ModelBuilder builder;
  builder.settings().substeps = 8;
  ClothSpec spec;
  spec.nx = spec.ny = 12;
  spec.spacing_m = 0.02;
  spec.particle_mass_kg = 0.01;
  const ClothIndices cloth = add_cloth(builder, spec);
  const std::int32_t left_frame = builder.add_frame(Pose::identity());
  const std::int32_t right_frame = builder.add_frame(Pose::identity());
  builder.bind_to_frame(cloth.first_particle, left_frame);
  builder.bind_to_frame(cloth.first_particle + spec.nx - 1, right_frame);
  const Model model = builder.build();
  State state = initial_state(model);
  const double pull = 0.1 * (spec.nx - 1) * spec.spacing_m / 2.0;  // corners 10 % beyond rest width
  const Outcome o = run(model, state, 120, [&](int) {
    StepInputs in;
    in.frame_poses = {{Eigen::Vector3d(-pull, 0, 0), Eigen::Quaterniond::Identity()},
                      {Eigen::Vector3d(pull, 0, 0), Eigen::Quaterniond::Identity()}};
    return in;
  });
  return judge("cloth pinned 10 % beyond its rest width (8 substeps)", o, 20.0,
               fmt::format("max abs(C)/L {:.3g}", max_c_over_l(model, state)));
}

std::vector<StabilityCase> bad_clusters() {
  std::vector<StabilityCase> cases;
  for (const bool inverted : {false, true})
    for (const auto policy : {InvertedClusterPolicy::fail, InvertedClusterPolicy::recover}) {
      ModelBuilder builder;
      builder.settings().inverted_clusters = policy;
      std::vector<std::int32_t> members;
      for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j)
          for (int i = 0; i < 3; ++i) members.push_back(builder.add_particle(0.02 * Eigen::Vector3d(i, j, k), 0.01));
      builder.add_cluster(members, 1.0);
      const Model model = builder.build();
      State state = initial_state(model);
      for (auto& p : state.positions_m)
        if (inverted)
          p.x() = -p.x();  // mirrored: determinant of the deformation -1
        else
          p = Eigen::Vector3d(0.02, 0.02, 0.02);  // collapsed to a point: singular polar decomposition
      const Outcome o = run(model, state, 30);
      cases.push_back(
          judge(fmt::format("cluster {} (policy {})", inverted ? "inverted (mirrored)" : "collapsed to a point",
                            policy == InvertedClusterPolicy::fail ? "fail" : "recover"),
                o, 10.0, ""));
    }
  return cases;
}

/// A 2 m/s tube (20 particles of radius 2 mm along z) hitting a thin capsule (radius 1 mm) or a thin open mesh
/// sheet lying below it, without gravity. Tunnelled = any particle centre ends below the obstacle.
StabilityCase tunnelling(bool mesh, int substeps, double margin_m, const std::string& why_expected) {
  ModelBuilder builder;
  builder.settings().substeps = substeps;
  builder.settings().gravity_m_per_s2.setZero();
  builder.settings().particle_radius_m = 0.002;
  std::int32_t previous = -1;
  for (int i = 0; i < 20; ++i) {
    const std::int32_t id = builder.add_particle({0.0, 0.05, 0.004 * i - 0.038}, 0.005, {}, {0.0, -2.0, 0.0});
    if (previous >= 0) builder.add_distance(previous, id, Stiffness::rigid());
    previous = id;
  }
  ShapeMaterial material;
  material.margin_m = margin_m;
  if (mesh) {
    geo::MeshData sheet;
    sheet.vertices = {{-0.1, 0, -0.1}, {0.1, 0, -0.1}, {0.1, 0, 0.1}, {-0.1, 0, 0.1}};
    sheet.triangles = {{0, 2, 1}, {0, 3, 2}};
    builder.add_shape(geo::TriangleMesh::build(sheet), Pose::identity(), material);
  } else {
    // Capsule of radius 1 mm along z (its local x turned onto z), right below the tube.
    const Pose along_z{Eigen::Vector3d::Zero(),
                       Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitY()))};
    builder.add_shape(geo::Capsule{0.001, 0.1}, along_z, material);
  }
  const Model model = builder.build();
  State state = initial_state(model);
  const Outcome o = run(model, state, 30);
  double lowest = 1e9;
  for (const auto& p : state.positions_m) lowest = std::min(lowest, p.y());
  StabilityCase c;
  c.name = fmt::format("2 m/s tube onto a thin {} , {} substep(s), margin {:g} mm",
                       mesh ? "mesh sheet" : "capsule (r 1 mm)", substeps, margin_m * 1000);
  c.demonstration = !why_expected.empty();
  c.why_expected = why_expected;
  if (o.status != SolverStatus::ok) {
    c.passed = !o.failure.empty();
    c.figure = fmt::format("clear engine error: {}", o.failure);
    return c;
  }
  const bool tunnelled = lowest < 0.0;
  c.passed = o.finite && !tunnelled;
  c.figure = fmt::format("{}; lowest particle y {:.4f} m ({}); motion per substep {:.1f} mm",
                         o.finite ? "finite" : "NON-FINITE", lowest, tunnelled ? "TUNNELLED" : "held above",
                         2000.0 * frame_dt_s / substeps);
  return c;
}

StabilityCase teleported_shape(int substeps) {
  ModelBuilder builder;
  builder.settings().substeps = substeps;
  builder.settings().particle_radius_m = 0.005;
  builder.settings().inverted_clusters = InvertedClusterPolicy::recover;
  std::vector<Eigen::Vector3d> rest;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        rest.push_back(0.01 * Eigen::Vector3d(i, j + 0.5, k));
        builder.add_particle(rest.back(), 1e-3);
      }
  geo::ClusterOptions options;
  options.seed_spacing_m = 0.02;
  options.member_radius_m = 0.028;
  for (const auto& cluster : geo::generate_clusters(rest, options)) builder.add_cluster(cluster.members, 0.5);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), {});
  const double top = 0.08;
  const std::int32_t frame =
      builder.add_frame({Eigen::Vector3d(0.035, top + 0.01, 0.035), Eigen::Quaterniond::Identity()});
  builder.add_shape(geo::Sphere{0.01}, Pose::identity(), {}, frame);
  const Model model = builder.build();
  State state = initial_state(model);
  // Frame 10: the sphere jumps 5 cm into the block in one frame; then stays.
  const Outcome o = run(model, state, 90, [&](int f) {
    StepInputs in;
    const double y = f < 10 ? top + 0.01 : top + 0.01 - 0.05;
    in.frame_poses = {{Eigen::Vector3d(0.035, y, 0.035), Eigen::Quaterniond::Identity()}};
    return in;
  });
  return judge(fmt::format("sphere teleported 5 cm into a soft block in one frame, {} substeps", substeps), o, 30.0,
               "");
}

StabilityCase dropped_column() {
  SolverPoint p;
  p.substeps = 4;
  p.iterations = 2;
  const Model model = hydrostatic_model(p, 6, 12, 6, 1.0);
  State state = initial_state(model);
  const Outcome o = run(model, state, 90);
  // Impact speed from 1 m: 4.4 m/s; splashes stay of that order.
  return judge("PBF column (432 particles) dropped from 1 m, 4 x 2", o, 15.0,
               fmt::format("max compression after 1.5 s {:.3f}", state.residuals.fluid_max_compression));
}

/// `count` particles at one point, each its own group (all pairs collide): runs in a child process with a time
/// limit (a pair search without a cap is quadratic; the engine caps neighbours per particle and reports the rows it
/// capped).
StabilityCase many_on_one_cell(int count, double timeout_s) {
  StabilityCase c;
  c.name = fmt::format("{} particles on one grid cell (all pairs collide), one frame", count);
  int pipe_fd[2];
  if (pipe(pipe_fd) != 0) {
    c.figure = "cannot create a pipe";
    return c;
  }
  const auto started = std::chrono::steady_clock::now();
  const pid_t child = fork();
  if (child == 0) {
    close(pipe_fd[0]);
    std::string message;
    try {
      ModelBuilder builder;
      builder.settings().particle_radius_m = 0.005;
      for (int i = 0; i < count; ++i)
        builder.add_particle(Eigen::Vector3d(1e-4 * (i % 7), 1e-4 * (i % 5), 1e-4 * (i % 3)), 1e-3, Phase{i, 0});
      const Model model = builder.build();
      State state = initial_state(model);
      const SolverStatus status = step(model, state);
      bool finite = true;
      for (const auto& p : state.positions_m) finite = finite && p.allFinite();
      message = status == SolverStatus::ok
                    ? (finite ? fmt::format("ok finite, {} neighbour rows capped at {}", state.neighbour_capped_rows,
                                            model.settings.max_particle_neighbours)
                              : "ok NON-FINITE")
                    : std::string("error ") + status_name(status) + ": " + state.failure;
    } catch (const std::exception& e) {
      message = std::string("error thrown: ") + e.what();
    }
    [[maybe_unused]] const auto written = write(pipe_fd[1], message.data(), message.size());
    close(pipe_fd[1]);
    _exit(0);
  }
  close(pipe_fd[1]);
  int status = 0;
  bool finished = false;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() < timeout_s) {
    if (waitpid(child, &status, WNOHANG) == child) {
      finished = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (!finished) {
    kill(child, SIGKILL);
    waitpid(child, &status, 0);
    close(pipe_fd[0]);
    c.passed = false;
    c.figure = fmt::format("HANG: no result within {:.0f} s (killed)", timeout_s);
    return c;
  }
  std::string message(512, '\0');
  const auto got = read(pipe_fd[0], message.data(), message.size());
  close(pipe_fd[0]);
  message.resize(got > 0 ? static_cast<std::size_t>(got) : 0);
  c.passed = message.rfind("ok finite", 0) == 0 || message.rfind("error", 0) == 0;
  c.figure = fmt::format("{} in {:.1f} s", message.empty() ? "child died without a result" : message, seconds);
  return c;
}
}  // namespace

std::vector<StabilityCase> run_stability(const StabilityOptions& options) {
  std::vector<StabilityCase> cases;
  cases.push_back(stiff_chain(0.0, 1000));
  cases.push_back(stiff_chain(1e-12, 1000));
  for (auto& c : precision_cases()) cases.push_back(std::move(c));
  cases.push_back(mass_ratio_chain(100.0));
  cases.push_back(mass_ratio_chain(1000.0));
  cases.push_back(one_substep_at_30hz());
  cases.push_back(clamped_tube_stretched());
  cases.push_back(cloth_pinned_beyond_rest());
  for (auto& c : bad_clusters()) cases.push_back(std::move(c));
  // Contacts are also found along each substep's path (swept), so a thin obstacle holds the tube however far it
  // moves per substep, margin or not: all counted.
  for (const bool mesh : {false, true})
    for (const auto& [substeps, margin_m] : {std::pair{1, 0.0}, {1, 0.035}, {16, 0.0}, {32, 0.0}})
      cases.push_back(tunnelling(mesh, substeps, margin_m, ""));
  cases.push_back(teleported_shape(1));
  cases.push_back(teleported_shape(8));
  cases.push_back(dropped_column());
  cases.push_back(many_on_one_cell(options.many_particles, options.hang_timeout_s));
  return cases;
}

std::string stability_markdown(const std::vector<StabilityCase>& cases, const std::string& command) {
  std::string out = fmt::format(
      "# eti bench stability\n\nCommand: `{}`\n\n| case | verdict | deciding figure |\n|---|---|---|\n", command);
  int passed = 0, counted = 0;
  for (const auto& c : cases) {
    const std::string verdict = c.demonstration ? (c.passed ? "pass (demo)" : "FAIL, not counted: " + c.why_expected)
                                                : (c.passed ? "pass" : "**FAIL**");
    out += fmt::format("| {} | {} | {} |\n", c.name, verdict, c.figure);
    if (!c.demonstration) {
      ++counted;
      passed += c.passed ? 1 : 0;
    }
  }
  out += fmt::format("\n{} of {} cases pass (demonstration rows not counted).\n", passed, counted);
  return out;
}
}  // namespace eti::bench
