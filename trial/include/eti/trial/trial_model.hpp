#pragma once
// A trial's model: everything about a trial that does not change while it runs (the scene, its sim::Model, the
// rigid meshes, the instruments, the probe table and labels, whether it runs haptics), immutable once built and
// shared by every TrialState that steps with it (advance.hpp). Built from a scene text: an ETI scene (format
// eti-scene, eti_airway) or the capsule-pusher test scene (format eti-test-scene, capsule_pusher.hpp).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "eti/airway/scene.hpp"
#include "eti/sim/model.hpp"
#include "eti/trial/frame.hpp"
#include "eti/trial/trial_state.hpp"

namespace eti::trial {

/// The capsule-pusher test scene: a particle block and the capsule frame that follows the pusher sensor.
struct CapsulePusherScene {
  sim::Model model;
  std::int32_t pusher_frame = -1;
  std::int32_t capsule_shape = -1;
};

/// Which sensor (by id) feeds each frame input; the hand controller is found by its kind.
struct SensorRoles {
  std::string laryngoscope;
  std::optional<std::string> ett_connector;
  bool hand_controller = false;
};

class TrialModel {
 public:
  /// Throws eti::Error for a scene without a laryngoscope or an ETT.
  explicit TrialModel(airway::AirwayScene scene);
  explicit TrialModel(CapsulePusherScene scene);
  // Workspaces and states refer to the scene it holds: never copied or moved.
  TrialModel(const TrialModel&) = delete;
  TrialModel& operator=(const TrialModel&) = delete;

  const std::string& scene_name() const { return scene_name_; }
  /// A fingerprint of the built model: a log whose fingerprint differs was recorded with another scene build and
  /// cannot be verified bit for bit.
  std::uint64_t fingerprint() const { return fingerprint_; }
  const sim::Model& sim_model() const;
  double frame_dt_s() const { return sim_model().settings.frame_dt_s; }
  const airway::AirwayScene* airway() const { return std::get_if<airway::AirwayScene>(&scene_); }
  const CapsulePusherScene* capsule_pusher() const { return std::get_if<CapsulePusherScene>(&scene_); }
  bool virtual_coupling() const { return virtual_coupling_; }

  const std::vector<InstrumentSpec>& instruments() const { return instruments_; }
  bool has_controls() const { return airway() != nullptr; }  // frames/controls
  const std::vector<ProbeSpec>& probe_specs() const { return probe_specs_; }
  const std::vector<std::string>& probe_labels() const { return probe_labels_; }  // probes/labels
  bool has_haptics() const { return has_haptics_; }                               // the haptic group
  const SensorRoles& sensors() const { return sensors_; }

  /// The state at time 0 (a copy to step).
  const TrialState& initial_state() const { return initial_state_; }

 private:
  std::variant<airway::AirwayScene, CapsulePusherScene> scene_;
  std::string scene_name_;
  std::uint64_t fingerprint_ = 0;
  bool virtual_coupling_ = false;
  bool has_haptics_ = false;
  std::vector<InstrumentSpec> instruments_;
  std::vector<ProbeSpec> probe_specs_;
  std::vector<std::string> probe_labels_;
  SensorRoles sensors_;
  TrialState initial_state_;
};

/// Builds the model a scene text describes: the capsule-pusher test scene (format "eti-test-scene") or an ETI scene
/// (format "eti-scene"). Throws eti::Error for a scene this build cannot simulate.
std::shared_ptr<const TrialModel> make_trial_model(std::string_view scene_text);
/// An ETI scene's model (format eti-scene). Throws eti::Error.
std::shared_ptr<const TrialModel> make_airway_trial_model(std::string_view scene_text);

/// A 64-bit fingerprint of a model: the hash of its initial state combined with its element counts and solver
/// settings.
std::uint64_t fingerprint_model(const sim::Model& model);
}  // namespace eti::trial
