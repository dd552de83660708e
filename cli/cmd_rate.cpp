// eti rate --cohort DIR --rater ID [--blind] [--shuffle --seed N] [--calibration DIR] [--model M.json] [-o
// ratings.csv]: the instructor's rating session in the replay viewer window (keys and the script syntax of --keys:
// eti/replay/replay_viewer.hpp and the README), on the scale of the scoring model the ratings are for. The frames
// draw each trial re-simulated from its log, as eti view does (--from-log: the log alone).
#include <fmt/format.h>

#include <iostream>
#include <limits>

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
struct RateCommand {
  eti::render::RatingSessionOptions options;
  std::string cohort, calibration, output = "ratings.csv", size = "960x560", backend = "auto";
  std::string script;  // keys instead of a window (batch use and tests)
  std::string model;
  double max_minutes = 600;
  int given_scale = 0;  // 0: the model's
  int threads = 1;
  bool from_log = false;
};

const eti::cli::Registration registration("rate", [](CLI::App& root) {
  auto command = std::make_shared<RateCommand>();
  CLI::App* app = root.add_subcommand("rate", "Rate trials in the replay viewer (blind, shuffled, resumable)");
  app->add_option("--cohort", command->cohort, "folder of trial logs (*.h5)")->required();
  app->add_option("--rater", command->options.rater_id, "rater id written with every rating")->required();
  app->add_flag("--blind", command->options.blind, "hide subject and session identity");
  app->add_flag("--shuffle", command->options.shuffle, "randomize the order (reproducibly, see --seed)");
  app->add_option("--seed", command->options.seed, "shuffle seed")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(0, std::numeric_limits<long long>::max()));
  app->add_option("--calibration", command->calibration, "folder of calibration trials rated first");
  app->add_option("--model", command->model, eti::cli::kModelHelp);
  app->add_option("--scale", command->given_scale, eti::cli::kScaleHelp)->check(CLI::Range(2, 9));
  app->add_option("-o,--output", command->output, "ratings CSV (appended; data-schema/ratings-v1.md)")
      ->capture_default_str();
  app->add_option("--size", command->size, "window WxH")->capture_default_str();
  app->add_option("--gl", command->backend, "auto | osmesa | egl")->capture_default_str();
  app->add_option("--keys", command->script,
                  "run without a window: this script of keys, bursts {...}, @wait MS; @click P; @drag P Q; "
                  "(as eti view)");
  app->add_option("--max-minutes", command->max_minutes, "close the window after this long")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0.01, 10000, "min"));
  app->add_flag("--from-log", command->from_log, "draw from the logs alone (rest tissue): no re-simulation");
  eti::cli::add_threads_option(*app, command->threads, "threads of the re-simulation");
  app->callback([command] {
    if (command->script.empty()) eti::render::require_display("eti rate", "--keys runs it without a window");
    eti::render::RatingSessionOptions options = command->options;
    options.cohort_dir = command->cohort;
    if (!command->calibration.empty()) options.calibration_dir = command->calibration;
    options.ratings_csv = command->output;
    options.scale = eti::cli::rating_scale("rate", command->model, command->given_scale);
    eti::render::RatingSession session(options);
    const auto [width, height] = eti::render::parse_image_size(command->size);
    auto context = eti::render::create_offscreen_context(eti::render::parse_gl_backend(command->backend));
    std::unique_ptr<eti::render::FrontEnd> front_end;
    if (!command->script.empty())
      front_end = std::make_unique<eti::render::ScriptedFrontEnd>(
          eti::render::ScriptedFrontEnd::parse(command->script, "--keys"));
    else
      front_end = eti::render::make_window_front_end("eti rate", command->max_minutes * 60);
    std::cout << fmt::format("{} trials, {} already rated by {}\n", session.trials().size(), session.rated_count(),
                             options.rater_id);
    eti::render::StateSourceFactory states;
    if (!command->from_log) {
      const int threads = command->threads;
      states = [threads](const std::filesystem::path& log) { return eti::cli::open_replayed_states(log, threads); };
    }
    const auto result = eti::render::run_rating_session(session, *front_end, *context, width, height, 15, states);
    std::cout << fmt::format("rated {} now; {} of {} done{} -> {}\n", result.rated_now, session.rated_count(),
                             session.trials().size(), result.completed ? "" : " (resume later)",
                             options.ratings_csv.string());
  });
});
}  // namespace
