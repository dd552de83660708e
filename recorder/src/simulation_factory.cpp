#include "eti/recorder/simulation_factory.hpp"

#include "eti/trial/trial_model.hpp"

namespace eti::recorder {
std::unique_ptr<Simulation> make_simulation(std::string_view scene_text) {
  return std::make_unique<Simulation>(trial::make_trial_model(scene_text));
}
}  // namespace eti::recorder
