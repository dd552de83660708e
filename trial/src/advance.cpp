#include "eti/trial/advance.hpp"

#include <fmt/format.h>

#include <atomic>

#include "eti/airway/scene.hpp"
#include "eti/schema/log_enums.hpp"
#include "workspace.hpp"

namespace eti::trial {
namespace {
// Every advance() marks its state with an origin no other call gives (kInitialOrigin and kUnknownOrigin excluded).
StateOrigin next_origin() {
  static std::atomic<StateOrigin> counter{kInitialOrigin};
  return counter.fetch_add(1, std::memory_order_relaxed) + 1;
}

// New caches for `model`, following its initial state.
void build_caches(const TrialModel& model, TrialWorkspace::Caches& caches) {
  caches = TrialWorkspace::Caches{};
  caches.model = &model;
  if (model.airway()) build_airway_caches(model, caches);
}
}  // namespace

TrialWorkspace::TrialWorkspace() : caches_(std::make_unique<Caches>()) {}
TrialWorkspace::TrialWorkspace(const TrialModel& model) : TrialWorkspace() { build_caches(model, *caches_); }
TrialWorkspace::~TrialWorkspace() = default;
TrialWorkspace::TrialWorkspace(TrialWorkspace&&) noexcept = default;
TrialWorkspace& TrialWorkspace::operator=(TrialWorkspace&&) noexcept = default;

FrameRecord advance(const TrialModel& model, TrialState& state, const FrameInputs& inputs,
                    const sim::ExecutionOptions& options, TrialWorkspace& workspace) {
  TrialWorkspace::Caches& caches = *workspace.caches_;
  if (caches.model != &model) build_caches(model, caches);  // a workspace serves one model at a time
  const bool stale = state.origin != caches.produced;
  // While the frame runs the caches follow no state: a frame that throws leaves them to be rebuilt.
  caches.produced = next_origin();
  state.origin = kUnknownOrigin;
  FrameRecord record = model.airway() ? advance_airway(model, state, inputs, options, caches, stale)
                                      : advance_capsule_pusher(model, state, inputs, options, caches);
  caches.produced = state.origin = next_origin();
  return record;
}

std::string TrialWorkspace::cost_summary() const {
  const FrameCost& cost = caches_->cost;
  if (cost.frames == 0 || caches_->model == nullptr || !caches_->model->airway()) return {};
  const double n = static_cast<double>(cost.frames);
  std::string line = fmt::format(
      "PBD step {:.2f} ms/frame (CPU of the calling thread {:.2f}), rigid layer + haptics {:.2f} (CPU {:.2f}), "
      "probes + snapshot {:.2f}",
      1e3 * cost.step_s / n, 1e3 * cost.step_cpu_s / n, 1e3 * cost.rigid_s / n, 1e3 * cost.rigid_cpu_s / n,
      1e3 * cost.probes_s / n);
  if (caches_->rigid) {
    const auto& i = caches_->rigid->interaction;
    line += fmt::format("; soft-mesh refits {} of {}", i.soft_mesh_refits(), i.soft_mesh_updates());
  }
  return line;
}

std::string outcome(const TrialModel& model, const TrialState& state) {
  const airway::AirwayScene* scene = model.airway();
  const airway::TubeOutcome tube = scene ? airway::ett_outcome(*scene, state.engine) : airway::TubeOutcome::outside;
  switch (tube) {
    case airway::TubeOutcome::airway:
      return std::string(schema::name(schema::Outcome::trachea));
    case airway::TubeOutcome::esophagus:
      return std::string(schema::name(schema::Outcome::esophagus));
    default:
      return std::string(schema::name(schema::Outcome::none));
  }
}
}  // namespace eti::trial
