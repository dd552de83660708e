#include "eti/replay/render_trial.hpp"

#include <fmt/format.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>

#include "eti/common/error.hpp"
#include "eti/replay/logged_trial.hpp"
#include "eti/replay/renderer.hpp"
#include "eti/replay/trial_scene.hpp"

namespace eti::render {
namespace fs = std::filesystem;
namespace {
bool is_video_path(const fs::path& path) {
  const std::string ext = path.extension().string();
  return ext == ".mp4" || ext == ".avi" || ext == ".mkv";
}

cv::Mat to_bgr(const Image& image) {
  const cv::Mat rgba(image.height, image.width, CV_8UC4, const_cast<std::uint8_t*>(image.rgba.data()));
  cv::Mat bgr;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  return bgr;
}

// Opens a writer on a temporary name beside the final one (renamed when complete), with `fourcc` or the fallback.
class AtomicVideo {
 public:
  AtomicVideo(const fs::path& path, const std::string& fourcc, double fps, int width, int height, std::string& note)
      : final_(path) {
    std::random_device entropy;
    temp_ = path.parent_path() / fmt::format(".{}.tmp{}{}", path.stem().string(), entropy(), path.extension().string());
    for (const std::string& code : {fourcc, std::string("mp4v"), std::string("MJPG")}) {
      if (code.size() != 4) throw Error(fmt::format("--fourcc '{}' is not four characters", code));
      writer_.open(temp_.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc(code[0], code[1], code[2], code[3]), fps,
                   cv::Size(width, height));
      if (writer_.isOpened()) {
        codec_ = code;
        if (code != fourcc) note = fmt::format("codec {} is not available here; wrote {}", fourcc, code);
        return;
      }
    }
    throw Error(fmt::format("cannot open a video writer for {}", path.string()));
  }
  ~AtomicVideo() {
    if (!committed_) {
      writer_.release();
      std::error_code ignored;
      fs::remove(temp_, ignored);
    }
  }
  void write(const Image& image) { writer_.write(to_bgr(image)); }
  void commit() {
    writer_.release();
    fs::rename(temp_, final_);
    committed_ = true;
  }
  const std::string& codec() const { return codec_; }

 private:
  fs::path final_, temp_;
  cv::VideoWriter writer_;
  std::string codec_;
  bool committed_ = false;
};

Image contact_sheet(const std::vector<Image>& tiles) {
  const int columns = std::min<int>(4, static_cast<int>(tiles.size()));
  const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
  const int tile_w = tiles[0].width / 2, tile_h = tiles[0].height / 2;  // half size keeps the sheet readable
  Image sheet;
  sheet.width = columns * tile_w;
  sheet.height = rows * tile_h;
  sheet.rgba.assign(static_cast<size_t>(sheet.width) * sheet.height * 4, 0);
  cv::Mat target(sheet.height, sheet.width, CV_8UC4, sheet.rgba.data());
  for (size_t i = 0; i < tiles.size(); ++i) {
    const cv::Mat source(tiles[i].height, tiles[i].width, CV_8UC4, const_cast<std::uint8_t*>(tiles[i].rgba.data()));
    const int column = static_cast<int>(i) % columns, row = static_cast<int>(i) / columns;
    cv::resize(source, target(cv::Rect(column * tile_w, row * tile_h, tile_w, tile_h)), cv::Size(tile_w, tile_h), 0, 0,
               cv::INTER_AREA);
  }
  for (size_t i = 3; i < sheet.rgba.size(); i += 4) sheet.rgba[i] = 255;
  return sheet;
}
}  // namespace

std::vector<double> output_frame_times(double from_s, double to_s, double fps) {
  if (!(fps > 0) || !std::isfinite(fps) || fps > 1000) throw Error(fmt::format("--fps {} is outside (0, 1000]", fps));
  if (!(to_s >= from_s)) throw Error(fmt::format("--from {} is after --to {}", from_s, to_s));
  std::vector<double> times;
  for (long k = 0;; ++k) {
    const double t = from_s + static_cast<double>(k) / fps;
    if (t > to_s + 1e-9) break;
    times.push_back(t);
  }
  return times;
}

std::pair<int, int> parse_image_size(const std::string& text) {
  int width = 0, height = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &width, &x, &height, &extra) != 3 || (x != 'x' && x != 'X') || width < 16 ||
      height < 16 || width > 4096 || height > 4096)
    throw Error(fmt::format("--size '{}': expected WxH with each side in 16..4096", text));
  return {width, height};
}

namespace {
// Opens the factory's source at the first frame asked for: a log whose anatomy cannot be drawn (a test scene) is
// never re-simulated.
class LazyStateSource : public StateSource {
 public:
  LazyStateSource(StateSourceFactory factory, fs::path log) : factory_(std::move(factory)), log_(std::move(log)) {}
  const sim::State& state_at(size_t frame) override {
    if (!source_) source_ = factory_(log_);
    return source_->state_at(frame);
  }

 private:
  StateSourceFactory factory_;
  fs::path log_;
  std::unique_ptr<StateSource> source_;
};
}  // namespace

RenderReport render_trial(const fs::path& log, const RenderOptions& options) {
  if (options.output.empty()) throw Error("render: no output (-o out.mp4 or -o frames/)");
  const LoggedTrial trial = read_logged_trial(log);
  const double from = options.from_s.value_or(trial.time_s.front());
  const double to = options.to_s.value_or(trial.time_s.back());
  if (from < trial.time_s.front() - 1e-9 || to > trial.time_s.back() + 1e-9)
    throw Error(fmt::format("--from/--to [{}, {}] s is outside the log's [{}, {}] s", from, to, trial.time_s.front(),
                            trial.time_s.back()));
  const std::vector<double> times = output_frame_times(from, to, options.fps);

  auto context = create_offscreen_context(options.backend);
  Renderer renderer(*context, options.width, options.height);
  std::optional<LazyStateSource> states;
  if (options.states) states.emplace(options.states, log);
  const TrialScene scene(trial, renderer, options.mesh_cell_m, states ? &*states : nullptr);
  ViewSettings settings = scene.default_settings();
  if (!options.camera.empty()) settings.orbit = parse_orbit_camera(options.camera, settings.orbit);

  RenderReport report;
  report.note = scene.anatomy_note();
  const bool video = is_video_path(options.output);
  std::optional<AtomicVideo> writer;
  if (video) {
    if (!options.output.parent_path().empty()) fs::create_directories(options.output.parent_path());
    std::string codec_note;
    writer.emplace(options.output, options.fourcc, options.fps, options.width, options.height, codec_note);
    report.codec = writer->codec();
    if (!codec_note.empty()) report.note += (report.note.empty() ? "" : "; ") + codec_note;
  } else {
    fs::create_directories(options.output);
    report.codec = "png";
  }
  std::vector<size_t> sheet_indices;
  if (options.contact_sheet) {
    const size_t count = std::min<size_t>(12, times.size());
    for (size_t i = 0; i < count; ++i) sheet_indices.push_back(count == 1 ? 0 : i * (times.size() - 1) / (count - 1));
  }
  std::vector<Image> sheet_tiles;
  for (size_t k = 0; k < times.size(); ++k) {
    const size_t frame = trial.frame_at(times[k]);
    const std::vector<ViewPane> panes = draw_view(renderer, scene.frame_scene(frame), options.view, settings);
    Image image = renderer.read_pixels();
    OverlayFrame overlay = scene.overlay_frame(frame);
    overlay.time_s = times[k] - trial.time_s.front();
    draw_overlays(image, panes, overlay, options.overlays);
    if (video)
      writer->write(image);
    else
      write_png(options.output / fmt::format("frame_{:06d}.png", k), image);
    if (std::find(sheet_indices.begin(), sheet_indices.end(), k) != sheet_indices.end()) sheet_tiles.push_back(image);
    ++report.frames;
    if (options.progress) options.progress(k + 1, times.size());
  }
  if (writer) writer->commit();
  if (options.contact_sheet && !sheet_tiles.empty()) {
    const fs::path sheet_path = video ? options.output.parent_path() / (options.output.stem().string() + "_contact.png")
                                      : options.output / "contact_sheet.png";
    write_png(sheet_path, contact_sheet(sheet_tiles));
    report.contact_sheet = sheet_path;
  }
  return report;
}
}  // namespace eti::render
