// Initial state, state hash and the scratch handle.
#include "eti/sim/state.hpp"

#include <algorithm>
#include <bit>

#include "workspace.hpp"

namespace eti::sim {
namespace detail {
ScratchHandle::ScratchHandle() : workspace_(std::make_unique<Workspace>()) {}
ScratchHandle::~ScratchHandle() = default;
ScratchHandle::ScratchHandle(const ScratchHandle&) : workspace_(std::make_unique<Workspace>()) {}
ScratchHandle& ScratchHandle::operator=(const ScratchHandle& other) {
  if (this != &other) workspace_ = std::make_unique<Workspace>();
  return *this;
}
ScratchHandle::ScratchHandle(ScratchHandle&&) noexcept = default;
ScratchHandle& ScratchHandle::operator=(ScratchHandle&&) noexcept = default;
Workspace& ScratchHandle::get() {
  if (!workspace_) workspace_ = std::make_unique<Workspace>();  // a moved-from state gets fresh scratch
  return *workspace_;
}
}  // namespace detail

const char* status_name(SolverStatus status) {
  switch (status) {
    case SolverStatus::ok:
      return "ok";
    case SolverStatus::non_finite:
      return "non_finite";
    case SolverStatus::exploding:
      return "exploding";
    case SolverStatus::degenerate_cluster:
      return "degenerate_cluster";
    case SolverStatus::inverted_cluster:
      return "inverted_cluster";
  }
  return "unknown";
}

State initial_state(const Model& model) {
  State state;
  state.positions_m = model.rest_positions_m;
  state.velocities_m_per_s = model.initial_velocities_m_per_s;
  for (std::size_t i = 0; i < model.particle_count(); ++i)
    if (model.inverse_masses_per_kg[i] == 0.0) state.velocities_m_per_s[i].setZero();
  state.frame_poses = model.initial_frame_poses;
  for (const KinematicBinding& binding : model.kinematic_bindings)
    state.positions_m[static_cast<std::size_t>(binding.particle)] =
        state.frame_poses[static_cast<std::size_t>(binding.frame)].apply(binding.local_offset_m);
  state.cluster_rotations.assign(model.clusters.size(), Eigen::Quaterniond::Identity());
  state.distance_lambdas.assign(model.distances.size(), 0.0);
  state.attachment_lambdas.assign(model.particle_attachments.size(), 0.0);
  state.bending_lambdas.assign(model.bendings.size(), 0.0);
  state.frame_attachment_lambdas.assign(model.frame_attachments.size(), 0.0);
  state.rng_state = 0x853c49e6748fea9bULL;
  state.particle_active.assign(model.particle_count(), 1);
  for (const FluidEmitter& emitter : model.emitters)
    std::fill_n(state.particle_active.begin() + emitter.first_particle, emitter.pool_size, std::uint8_t{0});
  state.emitter_counters.assign(model.emitters.size(), EmitterCounters{});
  return state;
}

namespace {
class Hasher {
 public:
  void word(std::uint64_t value) {
    hash_ = (hash_ ^ value) * 0x100000001b3ULL;
    hash_ ^= hash_ >> 29;
  }
  void number(double value) { word(std::bit_cast<std::uint64_t>(value)); }
  void vectors(const std::vector<Eigen::Vector3d>& values) {
    word(values.size());
    for (const Eigen::Vector3d& v : values) {
      number(v.x());
      number(v.y());
      number(v.z());
    }
  }
  void numbers(const std::vector<double>& values) {
    word(values.size());
    for (const double v : values) number(v);
  }
  std::uint64_t finish() const {
    std::uint64_t z = hash_ + 0x9e3779b97f4a7c15ULL;  // splitmix64 finaliser
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

 private:
  std::uint64_t hash_ = 0xcbf29ce484222325ULL;
};
}  // namespace

std::uint64_t state_hash(const State& state) {
  Hasher h;
  h.number(state.time_s);
  h.word(state.frame);
  h.vectors(state.positions_m);
  h.vectors(state.velocities_m_per_s);
  h.word(state.frame_poses.size());
  for (const Pose& pose : state.frame_poses) {
    for (int k = 0; k < 3; ++k) h.number(pose.position[k]);
    for (int k = 0; k < 4; ++k) h.number(pose.orientation.coeffs()[k]);
  }
  h.word(state.cluster_rotations.size());
  for (const Eigen::Quaterniond& q : state.cluster_rotations)
    for (int k = 0; k < 4; ++k) h.number(q.coeffs()[k]);
  h.numbers(state.distance_lambdas);
  h.numbers(state.attachment_lambdas);
  h.numbers(state.bending_lambdas);
  h.numbers(state.frame_attachment_lambdas);
  h.word(state.rng_state);
  h.word(state.particle_active.size());
  for (const std::uint8_t a : state.particle_active) h.word(a);
  h.word(state.emitter_counters.size());
  for (const EmitterCounters& c : state.emitter_counters) {
    h.word(c.requested);
    h.word(c.emitted);
    h.word(c.dropped);
    h.word(c.removed);
    h.word(static_cast<std::uint64_t>(c.active));
  }
  h.word(state.removed_fluid_particles);
  h.word(static_cast<std::uint64_t>(state.status));
  return h.finish();
}
}  // namespace eti::sim
