#pragma once
// `eti bench render`: frames per second of each view on the default (term) scene, per GL back-end, with and
// without video encoding.
#include <string>
#include <vector>

#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/views.hpp"

namespace eti::render {

struct RenderBenchRow {
  std::string backend;
  std::string view;
  double fps = 0;         // draw + read back + overlays
  double encode_fps = 0;  // the same plus the video encoder (0 when not measured)
  std::string codec;
};

/// Renders `frames` frames per view at `width` x `height` with a laryngoscope moving in the airway. Each timed pass
/// follows an untimed warm-up of `warmup_frames` frames of the same view (llvmpipe compiles shader variants on first
/// use of a state; without it the first pass measured would pay for them). `from_state`: every frame draws a
/// simulator State (the soft tissue skinned to its clusters and uploaded, the ETT tube rebuilt from its particles),
/// as `eti render` does; false: the log-only drawing (rest tissue on its carriers).
std::vector<RenderBenchRow> run_render_bench(const std::vector<GlBackend>& backends, const std::vector<ViewKind>& views,
                                             int width, int height, int frames, bool with_encoding,
                                             int warmup_frames = 10, bool from_state = true);
}  // namespace eti::render
