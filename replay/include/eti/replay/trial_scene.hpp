#pragma once
// A logged trial made drawable: the anatomy rebuilt from the logged scene text (eti::airway), its rigid carriers
// (head, mandible, table) moved by the logged controls, the instruments placed by their logged poses, and the
// overlay values of each frame taken from the probes and events.
//
// With a StateSource (the trial re-simulated from its log) a frame draws the simulator State: the bones on their
// frames, the soft tissue skinned to the state's clusters (the scene's own skinning carried onto the drawn mesh),
// the ETT as a tube along its particles and the active saliva particles as small spheres. Without one, what the log
// does not hold is not invented: soft tissue is drawn at rest on its carrier, the bones where
// airway::skeleton_frame_poses puts them for the logged controls (clamped to the scene's limits), the ETT straight
// along its connector frame. A scene text the airway cannot build (e.g. the minimal scene text of test logs)
// leaves the anatomy out: instruments and overlays only.
#include <memory>
#include <string>
#include <vector>

#include "eti/replay/logged_trial.hpp"
#include "eti/replay/overlays.hpp"
#include "eti/replay/state_source.hpp"
#include "eti/replay/views.hpp"

namespace eti::render {

class TrialScene {
 public:
  /// Uploads the meshes into `renderer` (which must outlive this). `mesh_cell_m` is the anatomy's
  /// marching-tetrahedra cell (coarser is faster to build and draw). `states` (may be null; must outlive this)
  /// gives the simulator State of each frame; it is ignored when the anatomy cannot be built. Throws eti::Error when
  /// a state does not fit the scene the log's text builds.
  TrialScene(const LoggedTrial& trial, Renderer& renderer, double mesh_cell_m = 0.002, StateSource* states = nullptr);
  ~TrialScene();
  TrialScene(const TrialScene&) = delete;
  TrialScene& operator=(const TrialScene&) = delete;

  /// The meshes placed for `frame`. With states this also updates the deforming meshes in the renderer (so draw
  /// the returned scene before asking for another frame).
  FrameScene frame_scene(size_t frame) const;
  OverlayFrame overlay_frame(size_t frame) const;
  /// Orbit around the mouth, sagittal section through the airway midline (or the instruments without anatomy).
  ViewSettings default_settings() const;
  /// Empty when the anatomy was built; else why it was left out.
  const std::string& anatomy_note() const { return anatomy_note_; }
  bool has_anatomy() const { return anatomy_note_.empty(); }
  /// True when frames are drawn from simulator states (a source was given and the anatomy was built).
  bool draws_state() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string anatomy_note_;
};
}  // namespace eti::render
