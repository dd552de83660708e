// eti bench render: frames per second of each view (free, xsec, scope, split) on the term scene at 640x480, with
// OSMesa and EGL, with and without H.264 encoding.
#include <fmt/format.h>

#include <iostream>
#include <sstream>

#include "eti/common/error.hpp"
#include "eti/replay/render_bench.hpp"
#include "eti/replay/render_trial.hpp"
#include "registry.hpp"

namespace {
struct BenchRenderOptions {
  std::string size = "640x480";
  std::string backends = "osmesa,egl";
  std::string views = "free,xsec,scope,split";
  int warmup = 10;
  int frames = 120;
  bool no_encoding = false;
  bool from_log = false;
};

const eti::cli::Registration registration("bench render", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<BenchRenderOptions>();
  CLI::App* app = bench.add_subcommand("render", "Rendering frames per second per view and GL back-end");
  app->add_option("--size", options->size, "WxH")->capture_default_str();
  app->add_option("--gl", options->backends, "comma list of osmesa, egl")->capture_default_str();
  app->add_option("--frames", options->frames, "frames per view")->capture_default_str()->check(CLI::Range(1, 100000));
  app->add_option("--views", options->views, "comma list of free, xsec, scope, split")->capture_default_str();
  app->add_option("--warmup", options->warmup, "untimed frames before each timed pass")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  app->add_flag("--no-encoding", options->no_encoding, "skip the video-encoding pass");
  app->add_flag("--from-log", options->from_log,
                "draw from the log alone (rest tissue) instead of a simulator state each frame");
  app->callback([options] {
    const auto [width, height] = eti::render::parse_image_size(options->size);
    std::vector<eti::render::GlBackend> backends;
    std::stringstream list(options->backends);
    for (std::string name; std::getline(list, name, ',');) backends.push_back(eti::render::parse_gl_backend(name));
    std::vector<eti::render::ViewKind> views;
    std::stringstream view_list(options->views);
    for (std::string name; std::getline(view_list, name, ',');) views.push_back(eti::render::parse_view_kind(name));
    const auto rows = eti::render::run_render_bench(backends, views, width, height, options->frames,
                                                    !options->no_encoding, options->warmup, !options->from_log);
    std::cout << fmt::format(
        "render benchmark: {}x{}, {} frames per view after {} warm-up frames, term scene, overlays on, {}\n", width,
        height, options->frames, options->warmup,
        options->from_log ? "drawn from the log (rest tissue)" : "drawn from a simulator state (skinned)");
    std::cout << fmt::format("{:<8} {:<6} {:>10} {:>16}\n", "backend", "view", "fps", "fps+encoding");
    for (const auto& row : rows)
      std::cout << fmt::format("{:<8} {:<6} {:>10.1f} {:>16}\n", row.backend, row.view, row.fps,
                               row.encode_fps > 0 ? fmt::format("{:.1f} ({})", row.encode_fps, row.codec) : "-");
  });
});
}  // namespace
