#pragma once
// PNG plots of one trial (cairo): the blade angles with their wavelet-denoised curves and the detected peaks, and
// the insertion depth and gum force over time with the trial's events.
#include <filesystem>
#include <vector>

#include "eti/features/features.hpp"

namespace eti::features {

/// Writes <out_dir>/<log stem>_angles.png and <out_dir>/<log stem>_depth_force.png (atomically; the directory is
/// created). Returns the written paths. Throws eti::Error when the log cannot be read.
std::vector<std::filesystem::path> write_trial_plots(const std::filesystem::path& log,
                                                     const std::filesystem::path& out_dir,
                                                     const FeatureParameters& params = {});

/// Frees cairo's and fontconfig's process-wide caches (text rendering allocates them once and never frees them,
/// which leak checkers report). Call at most once, at exit, when no plot is being drawn.
void release_plot_caches();
}  // namespace eti::features
