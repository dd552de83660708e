// eti replay --verify trial.h5 [--threads N] [--from T]: deterministic re-run checked bit for bit against the log.
#include <fmt/format.h>

#include <iostream>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/verify.hpp"
#include "json_summary.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace {
struct Options {
  std::string log;
  bool verify = false;
  int threads = 1;
  double from_s = -1;
  bool progress = false;
  bool json = false;
};

nlohmann::ordered_json replay_json(const std::string& log, const eti::recorder::VerifyResult& r) {
  nlohmann::ordered_json mismatch;  // null when identical
  if (!r.identical) mismatch = {{"frame", r.mismatch_frame}, {"stream", r.mismatch_stream}, {"message", r.message}};
  return {{"log_path", log},
          {"verified", r.identical},
          {"frame_count", r.frame_count},
          {"first_frame", r.first_frame},
          {"frames_checked", r.frames_checked},
          {"snapshot_tick", r.snapshot_tick >= 0 ? nlohmann::ordered_json(r.snapshot_tick) : nlohmann::ordered_json()},
          {"first_mismatch", mismatch},
          {"wall_s", r.wall_s},
          {"setup_wall_s", r.setup_wall_s},
          {"frames_per_s", r.replay_wall_s > 0 ? r.frames_checked / r.replay_wall_s : 0.0}};
}

const eti::cli::Registration registration("replay", [](CLI::App& root) {
  auto options = std::make_shared<Options>();
  CLI::App* command = root.add_subcommand("replay", "Re-run a recorded trial from its log");
  command->add_option("log", options->log, "trial log")->required();
  command->add_flag("--verify", options->verify,
                    "check every frame's hash, poses and probes bit for bit (what replay does; may be left out)");
  eti::cli::add_threads_option(*command, options->threads, "simulation threads");
  command
      ->add_option("--from", options->from_s,
                   "start at this trial time (s) through the nearest snapshot (default: the first frame)")
      ->check(eti::cli::finite_in(0.0, 1e9, "s"));
  command->add_flag("--progress", options->progress, "show progress on stderr also when it is not a terminal");
  eti::cli::add_json_flag(*command, options->json);
  command->callback([options] {
    eti::recorder::VerifyOptions verify;
    verify.threads = options->threads;
    if (options->from_s >= 0) verify.from_s = options->from_s;
    std::optional<eti::cli::Progress> frames;
    verify.progress = [&](std::int64_t done, std::int64_t total) {
      if (!frames) frames.emplace("eti replay", "frames", static_cast<double>(total), options->progress);
      frames->update(static_cast<double>(done));
    };
    const auto result = eti::recorder::verify_log(options->log, eti::recorder::make_simulation, verify);
    if (frames) frames->finish();
    if (options->json) eti::cli::print_json(replay_json(options->log, result));  // a mismatch too, then exit 1
    if (!result.identical) {
      std::cerr << fmt::format("eti: replay differs: {}: {}\n", options->log, result.message);
      throw eti::cli::ExitStatus{1};
    }
    if (options->json) return;
    std::cout << fmt::format(
        "{}: replay identical: {}; {:.2f} s wall ({:.2f} s rebuilding the scene and reading the log, then {:.1f} "
        "frames/s)\n",
        options->log, result.message, result.wall_s, result.setup_wall_s,
        result.replay_wall_s > 0 ? result.frames_checked / result.replay_wall_s : 0.0);
  });
});
}  // namespace
