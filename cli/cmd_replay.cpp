// eti replay --verify trial.h5 [--threads N] [--from T]: deterministic re-run checked bit for bit against the log.
#include <fmt/format.h>

#include <iostream>

#include "eti/common/error.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/verify.hpp"
#include "registry.hpp"

namespace {
struct Options {
  std::string log;
  bool verify = false;
  int threads = 1;
  double from_s = -1;
};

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
  command->callback([options] {
    eti::recorder::VerifyOptions verify;
    verify.threads = options->threads;
    if (options->from_s >= 0) verify.from_s = options->from_s;
    const auto result = eti::recorder::verify_log(options->log, eti::recorder::make_simulation, verify);
    if (!result.identical) {
      std::cerr << fmt::format("eti: replay differs: {}: {}\n", options->log, result.message);
      throw eti::cli::ExitStatus{1};
    }
    std::cout << fmt::format(
        "{}: replay identical: {}; {:.2f} s wall ({:.2f} s rebuilding the scene and reading the log, then {:.1f} "
        "frames/s)\n",
        options->log, result.message, result.wall_s, result.setup_wall_s,
        result.replay_wall_s > 0 ? result.frames_checked / result.replay_wall_s : 0.0);
  });
});
}  // namespace
