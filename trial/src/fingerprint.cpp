#include <bit>

#include "eti/sim/state.hpp"
#include "eti/sim/step.hpp"
#include "eti/trial/trial_model.hpp"

namespace eti::trial {
namespace {
std::uint64_t mix(std::uint64_t hash, std::uint64_t value) {
  // splitmix64 finaliser over the running value
  hash ^= value + 0x9e3779b97f4a7c15ULL + (hash << 6) + (hash >> 2);
  hash ^= hash >> 30;
  hash *= 0xbf58476d1ce4e5b9ULL;
  hash ^= hash >> 27;
  hash *= 0x94d049bb133111ebULL;
  return hash ^ (hash >> 31);
}
std::uint64_t bits(double value) { return std::bit_cast<std::uint64_t>(value); }
}  // namespace

std::uint64_t fingerprint_model(const sim::Model& model) {
  std::uint64_t hash = sim::state_hash(sim::initial_state(model));
  hash = mix(hash, sim::solver_revision);  // another engine revision would not replay the log bit for bit
  for (std::uint64_t count : {model.particle_count(), model.distances.size(), model.particle_attachments.size(),
                              model.bendings.size(), model.frame_attachments.size(), model.kinematic_bindings.size(),
                              model.clusters.size(), model.shapes.size(), model.initial_frame_poses.size()})
    hash = mix(hash, count);
  const sim::SolverSettings& s = model.settings;
  for (double value : {s.frame_dt_s, s.damping_per_s, s.particle_radius_m, s.particle_collision_margin_m,
                       s.particle_friction, s.gravity_m_per_s2.x(), s.gravity_m_per_s2.y(), s.gravity_m_per_s2.z()})
    hash = mix(hash, bits(value));
  hash = mix(hash, static_cast<std::uint64_t>(s.substeps));
  hash = mix(hash, static_cast<std::uint64_t>(s.iterations));
  for (double mass : model.masses_kg) hash = mix(hash, bits(mass));
  for (const auto& d : model.distances) hash = mix(hash, bits(d.rest_length_m) ^ bits(d.stretch.value));
  for (const auto& shape : model.shapes)
    hash = mix(hash, bits(shape.material.margin_m) ^ (static_cast<std::uint64_t>(shape.geometry.index()) << 56));
  return hash;
}
}  // namespace eti::trial
