#pragma once
// PNG plots of one trial (cairo): the blade angles with their wavelet-denoised curves and the detected peaks, and
// the insertion depth and gum force over time with the trial's events.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "eti/features/features.hpp"
#include "eti/features/intervals.hpp"

namespace eti::features {

/// Writes <out_dir>/<log stem>_angles.png and <out_dir>/<log stem>_depth_force.png (atomically; the directory is
/// created). Returns the written paths. Throws eti::Error when the log cannot be read.
std::vector<std::filesystem::path> write_trial_plots(const std::filesystem::path& log,
                                                     const std::filesystem::path& out_dir,
                                                     const FeatureParameters& params = {});

/// How the depth / force plot marks a trial's events over [t0_s, t1_s] drawn `width_px` wide: epiglottis contact as
/// intervals (a band, not a line and a label per touch), every other plotted event as a line whose label takes the
/// first of three rows with room since that row's last label (about 14 px); a line with no room is left unlabelled,
/// so a long trial's labels never overprint.
struct EventMarks {
  struct Line {
    double time_s = 0;
    std::string label;
    int row = -1;  // 0..2; -1: no label
  };
  std::vector<Line> lines;
  std::vector<std::pair<double, double>> epiglottis_contact_s;  // [start, end] of each contact
};
EventMarks event_marks(const std::vector<TimedEvent>& events, double t0_s, double t1_s, double width_px);

/// Frees cairo's and fontconfig's process-wide caches (text rendering allocates them once and never frees them,
/// which leak checkers report). Call at most once, at exit, when no plot is being drawn.
void release_plot_caches();
}  // namespace eti::features
