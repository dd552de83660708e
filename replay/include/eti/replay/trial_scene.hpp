#pragma once
// A logged trial made drawable: the anatomy rebuilt from the logged scene text (eti::airway), its rigid carriers
// (head, mandible, table) moved by the logged controls, the instruments placed by their logged poses, and the
// overlay values of each frame taken from the probes and events.
//
// What the log does not hold is not invented: soft tissue is drawn at rest on its carrier (the log keeps no
// per-frame soft-body state outside snapshots); the ETT is drawn straight along its connector frame. A scene text
// the airway cannot build (e.g. the minimal scene text of test logs) leaves the anatomy out: instruments and overlays
// only.
#include <memory>
#include <string>
#include <vector>

#include "eti/replay/logged_trial.hpp"
#include "eti/replay/overlays.hpp"
#include "eti/replay/views.hpp"

namespace eti::render {

class TrialScene {
 public:
  /// Uploads the meshes into `renderer` (which must outlive this). `mesh_cell_m` is the anatomy's
  /// marching-tetrahedra cell (coarser is faster to build and draw).
  TrialScene(const LoggedTrial& trial, Renderer& renderer, double mesh_cell_m = 0.002);
  ~TrialScene();
  TrialScene(const TrialScene&) = delete;
  TrialScene& operator=(const TrialScene&) = delete;

  FrameScene frame_scene(size_t frame) const;
  OverlayFrame overlay_frame(size_t frame) const;
  /// Orbit around the mouth, sagittal section through the airway midline (or the instruments without anatomy).
  ViewSettings default_settings() const;
  /// Empty when the anatomy was built; else why it was left out.
  const std::string& anatomy_note() const { return anatomy_note_; }
  bool has_anatomy() const { return anatomy_note_.empty(); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string anatomy_note_;
};
}  // namespace eti::render
