#include "eti/replay/render_bench.hpp"

#include <chrono>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <random>

#include "eti/airway/anatomy.hpp"
#include "eti/airway/instruments.hpp"
#include "eti/airway/scene.hpp"
#include "eti/replay/logged_trial.hpp"
#include "eti/replay/overlays.hpp"
#include "eti/replay/trial_scene.hpp"
#include "eti/schema/scene.hpp"

namespace eti::render {
namespace {
// A log in memory: the term scene, the blade tip sliding 2 cm down the airway toward the glottis over 2 s.
LoggedTrial bench_trial() {
  LoggedTrial trial;
  trial.trial_id = "bench";
  trial.scene_text = std::string(schema::builtin_scene_text("term-default"));
  trial.dt_s = 1.0 / 60.0;
  const airway::Anatomy anatomy = airway::build_anatomy(airway::anatomy_parameters(airway::PatientPreset::term));
  const airway::LaryngoscopeGeometry scope = airway::laryngoscope_geometry(airway::BladeSize::miller_1);
  const Eigen::Vector3d glottis = anatomy.landmarks.glottis_center_m;
  Eigen::Vector3d up = anatomy.landmarks.laryngeal_axis.direction.normalized();
  if (up.dot(anatomy.landmarks.mouth_entry_m - glottis) < 0) up = -up;
  LoggedInstrument& laryngoscope = trial.instruments["laryngoscope"];
  for (int i = 0; i < 120; ++i) {
    trial.time_s.push_back(i * trial.dt_s);
    geometry::Pose tip;
    tip.position = glottis + (0.03 - 0.02 * i / 119.0) * up;
    tip.orientation = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), -up);
    laryngoscope.poses.push_back(tip * scope.tip_camera.inverse());
    trial.gum_force_N.push_back(2.0 + 0.05 * i);
    trial.glottic_opening_frac.push_back(i / 119.0);
  }
  return trial;
}

// The scene's initial state for every frame: the per-frame work (skinning, uploads, the tube) is the same as for a
// replayed state; the simulation itself is not what this measures.
class InitialStates : public StateSource {
 public:
  explicit InitialStates(const std::string& scene_text)
      : state_(
            sim::initial_state(airway::build_airway_scene(schema::parse_scene(scene_text, "the bench scene")).model)) {}
  const sim::State& state_at(size_t) override { return state_; }

 private:
  sim::State state_;
};
}  // namespace

std::vector<RenderBenchRow> run_render_bench(const std::vector<GlBackend>& backends, const std::vector<ViewKind>& views,
                                             int width, int height, int frames, bool with_encoding, int warmup_frames,
                                             bool from_state) {
  const LoggedTrial trial = bench_trial();
  std::optional<InitialStates> states;
  if (from_state) states.emplace(trial.scene_text);
  std::vector<RenderBenchRow> rows;
  for (GlBackend backend : backends) {
    auto context = create_offscreen_context(backend);
    Renderer renderer(*context, width, height);
    const TrialScene scene(trial, renderer, 0.002, states ? &*states : nullptr);
    const ViewSettings settings = scene.default_settings();
    for (ViewKind kind : views) {
      RenderBenchRow row;
      row.backend = context->backend_name();
      row.view = view_kind_name(kind);
      for (int pass = 0; pass < (with_encoding ? 2 : 1); ++pass) {
        cv::VideoWriter writer;
        std::filesystem::path video;
        if (pass == 1) {
          std::random_device entropy;
          video = std::filesystem::temp_directory_path() / ("eti-bench-render-" + std::to_string(entropy()) + ".mp4");
          for (const char* code : {"avc1", "mp4v"}) {
            writer.open(video.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc(code[0], code[1], code[2], code[3]), 30,
                        cv::Size(width, height));
            if (writer.isOpened()) {
              row.codec = code;
              break;
            }
          }
        }
        auto render_frame = [&](int i) {
          const size_t frame = static_cast<size_t>(i) % trial.frame_count();
          const auto panes = draw_view(renderer, scene.frame_scene(frame), kind, settings);
          Image image = renderer.read_pixels();
          draw_overlays(image, panes, scene.overlay_frame(frame), OverlayToggles{});
          if (writer.isOpened()) {
            const cv::Mat rgba(image.height, image.width, CV_8UC4, image.rgba.data());
            cv::Mat bgr;
            cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
            writer.write(bgr);
          }
        };
        for (int i = 0; i < warmup_frames; ++i) render_frame(i);
        const auto start = std::chrono::steady_clock::now();
        for (int i = 0; i < frames; ++i) render_frame(i);
        writer.release();
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        (pass == 0 ? row.fps : row.encode_fps) = frames / seconds;
        if (!video.empty()) std::filesystem::remove(video);
      }
      rows.push_back(row);
    }
  }
  return rows;
}
}  // namespace eti::render
