#pragma once
// `eti render`: a trial log to a video or PNG frames. With a StateSourceFactory the frames draw the re-simulated
// State (skinned tissue, bent ETT, saliva); without one, the log alone (rest anatomy on the logged controls). Same
// log and options give the same frames, byte for byte (single-threaded llvmpipe rasterisation, deterministic
// replay, no clocks in the picture).
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/overlays.hpp"
#include "eti/replay/state_source.hpp"
#include "eti/replay/views.hpp"

namespace eti::render {

struct RenderOptions {
  ViewKind view = ViewKind::split;
  std::optional<double> from_s, to_s;  // default: the whole log
  double fps = 30.0;
  int width = 640;
  int height = 480;
  std::string camera;  // "AZ,EL,DIST[,TX,TY,TZ]" for the free view; "" = default around the mouth
  OverlayToggles overlays;
  GlBackend backend = GlBackend::automatic;
  /// A video (.mp4, .avi, .mkv) or a directory for frame_NNNNNN.png files.
  std::filesystem::path output;
  bool contact_sheet = false;   // also a PNG grid of up to 12 evenly spaced frames
  std::string fourcc = "avc1";  // H.264; falls back to mp4v (MPEG-4 part 2) when the encoder is missing
  double mesh_cell_m = 0.002;
  /// Re-simulates the log for the frames' states; empty: draw from the log alone.
  StateSourceFactory states;
  /// Called after every written frame with the frames written and the frames to write; for progress lines.
  std::function<void(std::size_t done, std::size_t total)> progress;
};

struct RenderReport {
  int frames = 0;
  std::string codec;  // the FOURCC written, "png" for frames
  std::string note;   // e.g. why the anatomy is missing, or a codec fallback
  std::optional<std::filesystem::path> contact_sheet;
};

/// Times of the output frames: from, from + 1/fps, ... up to `to` (inclusive within 1e-9 s).
std::vector<double> output_frame_times(double from_s, double to_s, double fps);

/// Renders `log`; throws eti::Error for bad options or a bad log. Outputs are written atomically.
RenderReport render_trial(const std::filesystem::path& log, const RenderOptions& options);

/// Parses "WxH" (each 16..4096); throws eti::Error otherwise.
std::pair<int, int> parse_image_size(const std::string& text);
}  // namespace eti::render
