// eti view TRIAL.h5 [--rater ID -o ratings.csv --model M.json --scale N] [--keys K | --script FILE]: the instructor's
// replay viewer for one trial (keys and the script syntax: eti/replay/replay_viewer.hpp and the README). The frames
// draw the trial re-simulated from its log (--from-log: the log alone). A number key rates the trial (appended to the
// ratings CSV the moment it is given) on the scale of the scoring model the ratings are for.
#include <fmt/format.h>

#include <fstream>
#include <iostream>
#include <iterator>

#include "eti/common/error.hpp"
#include "eti/replay/display.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/rating_session.hpp"
#include "eti/replay/render_trial.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "rating_scale.hpp"
#include "registry.hpp"
#include "replay_states.hpp"

namespace {
struct ViewCommand {
  std::string log, rater, output = "ratings.csv", size = "960x560", backend = "auto", keys, script, model;
  int scale = 0;  // 0: the model's
  int threads = 1;
  int frame_ms = 15;
  bool from_log = false;
  double max_minutes = 600;
};

const eti::cli::Registration registration("view", [](CLI::App& root) {
  auto command = std::make_shared<ViewCommand>();
  CLI::App* app = root.add_subcommand("view", "Replay one trial in the viewer window (play, seek, orbit, rate)");
  app->add_option("log", command->log, "trial log (.h5)")->required();
  app->add_option("--rater", command->rater, "rater id: number keys 1..scale then rate the trial");
  app->add_option("-o,--output", command->output, "ratings CSV the ratings are appended to (data-schema/ratings-v1.md)")
      ->capture_default_str();
  app->add_option("--model", command->model, eti::cli::kModelHelp);
  app->add_option("--scale", command->scale, eti::cli::kScaleHelp)->check(CLI::Range(2, 9));
  app->add_option("--size", command->size, "window WxH")->capture_default_str();
  app->add_option("--gl", command->backend, "auto | osmesa | egl")->capture_default_str();
  app->add_option("--keys", command->keys,
                  "run without a window: this script of keys, bursts {...}, @wait MS; @click P; @drag P Q;");
  app->add_option("--script", command->script, "run without a window: the script in this file (as --keys)");
  app->add_flag("--from-log", command->from_log, "draw from the log alone (rest tissue): no re-simulation");
  eti::cli::add_threads_option(*app, command->threads, "threads of the re-simulation");
  app->add_option("--frame-ms", command->frame_ms, "shortest wall time per frame while playing, ms")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app->add_option("--max-minutes", command->max_minutes, "close the window after this long")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0.01, 10000, "min"));
  app->callback([command] {
    if (!command->keys.empty() && !command->script.empty()) throw eti::Error("view: give --keys or --script, not both");
    std::string keys = command->keys, source = "--keys";
    if (!command->script.empty()) {
      std::ifstream in(command->script, std::ios::binary);
      if (!in) throw eti::Error(fmt::format("view: cannot read the key script {}", command->script));
      keys.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      source = command->script;
    }
    std::vector<eti::render::ScriptTurn> script;
    if (!command->keys.empty() || !command->script.empty())
      script = eti::render::ScriptedFrontEnd::parse(keys, source);
    else
      eti::render::require_display("eti view", "--keys or --script runs it without a window");
    const eti::render::LoggedTrial trial = eti::render::read_logged_trial(command->log);
    std::optional<eti::render::ViewRating> rating;
    if (!command->rater.empty())
      rating = eti::render::ViewRating{command->output, command->rater,
                                       trial.trial_id.empty() ? command->log : trial.trial_id,
                                       eti::cli::rating_scale("view", command->model, command->scale)};
    const auto [width, height] = eti::render::parse_image_size(command->size);
    auto context = eti::render::create_offscreen_context(eti::render::parse_gl_backend(command->backend));
    std::unique_ptr<eti::render::StateSource> states;
    if (!command->from_log) states = eti::cli::open_replayed_states(command->log, command->threads);
    std::vector<std::string> captions = {trial.trial_id};
    if (rating) captions.push_back(fmt::format("rate 1-{} with the number keys, c: comment", rating->scale));
    eti::render::ReplayViewer viewer(*context, trial, width, height, captions, states.get());
    std::unique_ptr<eti::render::FrontEnd> front_end;
    if (!command->keys.empty() || !command->script.empty())
      front_end = std::make_unique<eti::render::ScriptedFrontEnd>(std::move(script));
    else
      front_end = eti::render::make_window_front_end("eti view", command->max_minutes * 60);
    const eti::render::ViewRunResult result = eti::render::run_viewer(viewer, *front_end, rating, command->frame_ms);
    std::cout << fmt::format(
        "eti view: closed at frame {} (t = {:.4f} s), layout {}, {} rating(s) given{}\n", result.frame, result.time_s,
        eti::render::view_kind_name(result.layout), result.ratings_given,
        result.ratings_given ? fmt::format(" (last {}) -> {}", result.last_score, command->output) : "");
    if (result.played_wall_s > 0)
      std::cout << fmt::format(
          "eti view: played {:.3f} s of the trial in {:.3f} s wall (x{:.3f}), {} frames shown ({:.1f}/s; the log has "
          "{:.0f}/s)\n",
          result.played_trial_s, result.played_wall_s, result.played_trial_s / result.played_wall_s,
          result.played_frames, result.played_frames / result.played_wall_s, trial.dt_s > 0 ? 1.0 / trial.dt_s : 0.0);
  });
});
}  // namespace
