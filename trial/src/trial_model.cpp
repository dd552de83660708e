#include "eti/trial/trial_model.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/interaction/scene_interaction.hpp"
#include "eti/schema/scene.hpp"
#include "eti/trial/capsule_pusher.hpp"
#include "workspace.hpp"

namespace eti::trial {
TrialModel::TrialModel(airway::AirwayScene scene) : scene_(std::move(scene)) {
  const airway::AirwayScene& s = std::get<airway::AirwayScene>(scene_);
  if (!s.laryngoscope || !s.ett)
    throw Error(fmt::format("scene '{}': the recorder needs a laryngoscope and an ETT", s.description.name));
  scene_name_ = s.description.name;
  fingerprint_ = fingerprint_model(s.model);
  virtual_coupling_ = s.description.laryngoscope->coupling == "virtual";
  has_haptics_ = virtual_coupling_ && s.description.haptics.has_value();
  instruments_ = {{"laryngoscope", virtual_coupling_}, {"ett", false}};
  probe_specs_ = airway_probe_specs(virtual_coupling_);
  if (virtual_coupling_) probe_labels_ = interaction::SceneInteraction::label_names();
  sensors_ = {s.description.laryngoscope->sensor, s.description.ett->sensor, true};
  initial_state_ = airway_initial_state(s, virtual_coupling_);
}

TrialModel::TrialModel(CapsulePusherScene scene) : scene_(std::move(scene)) {
  const CapsulePusherScene& s = std::get<CapsulePusherScene>(scene_);
  scene_name_ = "capsule-pusher";
  fingerprint_ = fingerprint_model(s.model);
  instruments_ = {{"laryngoscope", false}};
  probe_specs_ = {{"blade_tip_position_m", 3}, {"gum_force_N", 1}, {"blade_in_mouth", 1}};
  sensors_ = {std::string(kCapsulePusherSensor), std::nullopt, false};
  initial_state_.engine = sim::initial_state(s.model);
  initial_state_.origin = kInitialOrigin;
}

const sim::Model& TrialModel::sim_model() const {
  if (const auto* s = airway()) return s->model;
  return capsule_pusher()->model;
}

std::shared_ptr<const TrialModel> make_airway_trial_model(std::string_view scene_text) {
  return std::make_shared<const TrialModel>(airway::build_airway_scene(schema::parse_scene(scene_text, "scene")));
}

std::shared_ptr<const TrialModel> make_trial_model(std::string_view scene_text) {
  if (is_capsule_pusher_scene(scene_text)) return make_capsule_pusher_model(scene_text);
  return make_airway_trial_model(scene_text);
}
}  // namespace eti::trial
