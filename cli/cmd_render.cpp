// eti render TRIAL.h5 --view free|xsec|scope|split -o out.mp4|frames/: the views of a logged trial. The frames draw
// the trial re-simulated from its log (skinned tissue, the bent ETT, saliva); --from-log draws from the log alone.
#include <fmt/format.h>

#include <iostream>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/replay/render_trial.hpp"
#include "json_summary.hpp"
#include "progress.hpp"
#include "registry.hpp"
#include "replay_states.hpp"

namespace {
struct RenderCommand {
  std::string log;
  std::string view = "split";
  std::string size = "640x480";
  std::string overlays = "all";
  std::string backend = "auto";
  std::string output;
  std::optional<double> from_s, to_s;
  bool from_log = false;
  int threads = 1;
  bool progress = false;
  bool json = false;
  eti::render::RenderOptions options;
};

const eti::cli::Registration registration("render", [](CLI::App& root) {
  auto command = std::make_shared<RenderCommand>();
  CLI::App* app = root.add_subcommand("render", "Render a trial log's views to a video or PNG frames");
  app->add_option("log", command->log, "trial log (.h5)")->required();
  app->add_option("--view", command->view, "free | xsec | scope | split (fig. 5.1)")->capture_default_str();
  app->add_option("--from", command->from_s, "start time, s (default: the first frame)")
      ->check(eti::cli::finite_in(0.0, 1e9, "s"));
  app->add_option("--to", command->to_s, "end time, s (default: the last frame)")
      ->check(eti::cli::finite_in(0.0, 1e9, "s"));
  app->add_option("--fps", command->options.fps, "output frames per second")
      ->capture_default_str()
      ->check(eti::cli::finite_in(1, 240, "frames/s"));
  app->add_option("--size", command->size, "WxH pixels")->capture_default_str();
  app->add_option("--camera", command->options.camera, "free view orbit AZ,EL,DIST[,TX,TY,TZ] (deg, m)");
  app->add_option("--overlays", command->overlays,
                  "all | none | comma list of axes,gum,laser,glottis,timer,outcome,trajectory,captions")
      ->capture_default_str();
  app->add_option("--gl", command->backend, "auto | osmesa | egl")->capture_default_str();
  app->add_option("--fourcc", command->options.fourcc, "video codec (falls back to mp4v when missing)")
      ->capture_default_str();
  app->add_flag("--contact-sheet", command->options.contact_sheet, "also write a PNG grid of 12 frames");
  app->add_flag("--from-log", command->from_log,
                "draw from the log alone (rest tissue, straight ETT, no saliva): no re-simulation");
  eti::cli::add_threads_option(*app, command->threads, "threads of the re-simulation");
  app->add_option("-o,--output", command->output, "out.mp4 | out.avi | frames directory")->required();
  app->add_flag("--progress", command->progress, "show progress on stderr also when it is not a terminal");
  eti::cli::add_json_flag(*app, command->json);
  app->callback([command] {
    eti::render::RenderOptions options = command->options;
    std::optional<eti::cli::Progress> frames;
    options.progress = [&](std::size_t done, std::size_t total) {
      if (!frames) frames.emplace("eti render", "frames", static_cast<double>(total), command->progress);
      frames->update(static_cast<double>(done));
    };
    options.view = eti::render::parse_view_kind(command->view);
    std::tie(options.width, options.height) = eti::render::parse_image_size(command->size);
    options.overlays = eti::render::parse_overlay_toggles(command->overlays);
    options.backend = eti::render::parse_gl_backend(command->backend);
    options.from_s = command->from_s;
    options.to_s = command->to_s;
    options.output = command->output;
    if (!command->from_log) {
      const int threads = command->threads;
      options.states = [threads](const std::filesystem::path& log) {
        return eti::cli::open_replayed_states(log, threads);
      };
    }
    const eti::render::RenderReport report = eti::render::render_trial(command->log, options);
    if (frames) frames->finish();
    if (!report.note.empty()) std::cerr << fmt::format("eti render: note: {}\n", report.note);
    if (command->json)
      return eti::cli::print_json(
          {{"log_path", command->log},
           {"output_path", command->output},
           {"frames", report.frames},
           {"codec", report.codec},
           {"contact_sheet_path",
            report.contact_sheet ? nlohmann::ordered_json(report.contact_sheet->string()) : nlohmann::ordered_json()},
           {"note", report.note.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(report.note)}});
    std::cout << fmt::format("{}: {} frames ({}) -> {}\n", command->log, report.frames, report.codec, command->output);
    if (report.contact_sheet) std::cout << fmt::format("contact sheet: {}\n", report.contact_sheet->string());
  });
});
}  // namespace
