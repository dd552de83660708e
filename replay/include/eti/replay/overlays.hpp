#pragma once
// The enhanced-visualisation overlays of seed 5.7, drawn with cairo onto a rendered frame, each switchable: the
// oral / pharyngeal / laryngeal axes, the colour-coded force on the upper gums (green acceptable, red excessive),
// the laser dot of the sight line with the structure's name (green on the glottis), the % glottic opening on the
// handle, a timer, the outcome message and the blade-tip trajectory. What is drawn as text is returned, so tests
// (and the blind rating mode) can read what is on screen.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "eti/replay/renderer.hpp"
#include "eti/replay/views.hpp"

namespace eti::render {

struct OverlayToggles {
  bool axes = true;
  bool gum_force = true;
  bool laser = true;
  bool glottic_opening = true;
  bool timer = true;
  bool outcome = true;
  bool trajectory = true;
  bool captions = true;  // free text lines (trial label, viewer help)
};
/// "all", "none" or a comma list of axes, gum, laser, glottis, timer, outcome, trajectory, captions; throws
/// eti::Error on an unknown name.
OverlayToggles parse_overlay_toggles(const std::string& text);

struct OverlayAxis {
  std::string name;  // "oral", "pharyngeal", "laryngeal"
  Eigen::Vector3d pivot_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
  double half_length_m = 0.03;
};

/// What the overlays show for one frame; absent values draw nothing.
struct OverlayFrame {
  double time_s = 0.0;
  std::vector<OverlayAxis> axes;
  std::optional<double> gum_force_N;
  double gum_force_excessive_N = 10.0;  // fully red at and above this
  std::optional<Eigen::Vector3d> upper_gum_m;
  std::optional<Eigen::Vector3d> sightline_hit_m;
  std::string sightline_label;  // "" when nothing named is hit
  std::optional<double> glottic_opening_frac;
  std::optional<Eigen::Vector3d> handle_m;  // where the % glottic opening is written
  std::string outcome_message;              // "" while the trial runs
  std::vector<Eigen::Vector3d> trajectory_m;
  std::vector<std::string> captions;  // top-right lines
};

struct DrawnText {
  std::string text;
  double x_px = 0;
  double y_px = 0;
  Eigen::Vector3f rgb = Eigen::Vector3f::Ones();
};

/// The gum-force colour: green at 0 N to red at `excessive_N` (linear in between, clamped), linear RGB.
Eigen::Vector3f gum_force_rgb(double force_N, double excessive_N);
/// Laser dot colour: green on the glottis, red elsewhere.
Eigen::Vector3f laser_dot_rgb(const std::string& label);

/// Draws the enabled overlays into `image` (whose panes `panes` describe) and returns every text drawn.
std::vector<DrawnText> draw_overlays(Image& image, const std::vector<ViewPane>& panes, const OverlayFrame& frame,
                                     const OverlayToggles& toggles);
}  // namespace eti::render
