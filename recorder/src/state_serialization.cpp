#include "eti/recorder/state_serialization.hpp"

#include <fmt/format.h>

#include <cstring>

#include "byte_codec.hpp"
#include "eti/common/error.hpp"

namespace eti::recorder {
namespace {
constexpr char kMagic[12] = "eti-state-2";
constexpr char kTrialMagic[18] = "eti-trial-state-2";
constexpr std::uint8_t kSectionHere = 0;
constexpr std::uint8_t kSectionEarlier = 1;
}  // namespace

std::vector<std::uint8_t> serialize_state(const sim::Model& model, const sim::State& state) {
  return serialize_state(model, state, model.rest_positions_m);
}

std::vector<std::uint8_t> serialize_state(const sim::Model& model, const sim::State& state,
                                          const std::vector<Eigen::Vector3d>& reference_positions_m) {
  ByteWriter w;
  w.out.insert(w.out.end(), kMagic, kMagic + sizeof kMagic);
  w.put(state.time_s);
  w.put<std::uint64_t>(state.frame);
  w.put<std::uint64_t>(state.rng_state);
  w.put(static_cast<std::uint8_t>(state.status));
  if (state.positions_m.size() != model.particle_count())
    throw Error(fmt::format("{}: the state has {} particles, the model {}", kStateFormat, state.positions_m.size(),
                            model.particle_count()));
  if (reference_positions_m.size() != model.particle_count())
    throw Error(fmt::format("{}: {} reference positions for {} particles", kStateFormat, reference_positions_m.size(),
                            model.particle_count()));
  w.put_xor_vectors(state.positions_m, reference_positions_m);
  w.put_vectors(state.velocities_m_per_s);
  w.put<std::uint64_t>(state.frame_poses.size());
  for (const auto& pose : state.frame_poses) w.put_pose(pose);
  w.put<std::uint64_t>(state.cluster_rotations.size());
  for (const auto& q : state.cluster_rotations) w.put_quaternion(q);
  w.put_list(state.distance_lambdas);
  w.put_list(state.attachment_lambdas);
  w.put_list(state.bending_lambdas);
  w.put_list(state.frame_attachment_lambdas);
  w.put<std::uint64_t>(state.particle_active.size());
  w.out.insert(w.out.end(), state.particle_active.begin(), state.particle_active.end());
  w.put<std::uint64_t>(state.emitter_counters.size());
  for (const auto& c : state.emitter_counters) {
    w.put<std::uint64_t>(c.requested);
    w.put<std::uint64_t>(c.emitted);
    w.put<std::uint64_t>(c.dropped);
    w.put<std::uint64_t>(c.removed);
    w.put<std::int32_t>(c.active);
  }
  w.put<std::uint64_t>(state.removed_fluid_particles);
  w.put<std::uint64_t>(state.failure.size());
  w.out.insert(w.out.end(), state.failure.begin(), state.failure.end());
  return std::move(w.out);
}

sim::State deserialize_state(const sim::Model& model, std::span<const std::uint8_t> bytes) {
  return deserialize_state(model, bytes, model.rest_positions_m);
}

sim::State deserialize_state(const sim::Model& model, std::span<const std::uint8_t> bytes,
                             const std::vector<Eigen::Vector3d>& reference_positions_m) {
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw Error("snapshot is not in the eti-state-2 format");
  ByteReader r(bytes.subspan(sizeof kMagic), kStateFormat);
  sim::State state = sim::initial_state(model);
  state.time_s = r.get<double>();
  state.frame = r.get<std::uint64_t>();
  state.rng_state = r.get<std::uint64_t>();
  const auto status = r.get<std::uint8_t>();
  if (status > static_cast<std::uint8_t>(sim::SolverStatus::inverted_cluster))
    throw Error(fmt::format("eti-state-2 snapshot has an unknown solver status {}", status));
  state.status = static_cast<sim::SolverStatus>(status);
  const size_t particles = model.particle_count();
  if (reference_positions_m.size() != particles)
    throw Error(fmt::format("{} snapshot: {} reference positions for {} particles", kStateFormat,
                            reference_positions_m.size(), particles));
  state.positions_m = r.xor_vectors(reference_positions_m, "positions");
  state.velocities_m_per_s.resize(r.count(particles, "velocities"));
  for (auto& v : state.velocities_m_per_s) v = r.vector();
  state.frame_poses.resize(r.count(model.initial_frame_poses.size(), "frame poses"));
  for (auto& pose : state.frame_poses) pose = r.pose();
  state.cluster_rotations.resize(r.count(model.clusters.size(), "cluster rotations"));
  for (auto& q : state.cluster_rotations) q = r.quaternion();
  r.list(state.distance_lambdas, model.distances.size(), "distance multipliers");
  r.list(state.attachment_lambdas, model.particle_attachments.size(), "attachment multipliers");
  r.list(state.bending_lambdas, model.bendings.size(), "bending multipliers");
  r.list(state.frame_attachment_lambdas, model.frame_attachments.size(), "frame-attachment multipliers");
  state.particle_active.resize(r.count(particles, "activity flags"));
  for (auto& flag : state.particle_active) flag = r.get<std::uint8_t>();
  state.emitter_counters.resize(r.count(model.emitters.size(), "emitters"));
  for (auto& c : state.emitter_counters) {
    c.requested = r.get<std::uint64_t>();
    c.emitted = r.get<std::uint64_t>();
    c.dropped = r.get<std::uint64_t>();
    c.removed = r.get<std::uint64_t>();
    c.active = r.get<std::int32_t>();
  }
  state.removed_fluid_particles = r.get<std::uint64_t>();
  const auto failure_size = r.get<std::uint64_t>();
  if (failure_size > bytes.size()) throw Error("eti-state-2 snapshot is truncated in its failure text");
  state.failure.resize(failure_size);
  for (char& c : state.failure) c = static_cast<char>(r.get<std::uint8_t>());
  if (!r.at_end()) throw Error("eti-state-2 snapshot has trailing bytes");
  return state;
}

std::vector<std::uint8_t> pack_trial_state(const TrialStateBytes& parts) {
  ByteWriter w;
  w.out.insert(w.out.end(), kTrialMagic, kTrialMagic + sizeof kTrialMagic);
  w.put<std::uint64_t>(parts.sections.size());
  for (const SnapshotSection& section : parts.sections) {
    w.put<std::uint8_t>(section.earlier_tick ? kSectionEarlier : kSectionHere);
    if (section.earlier_tick) {
      w.put<std::int64_t>(*section.earlier_tick);
      continue;
    }
    w.put<std::uint64_t>(section.bytes.size());
    w.put_bytes(section.bytes);
  }
  w.put<std::uint64_t>(parts.engine.size());
  w.put_bytes(parts.engine);
  w.put_bytes(parts.trial_part);
  return std::move(w.out);
}

TrialStateBytes unpack_trial_state(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < sizeof kTrialMagic || std::memcmp(bytes.data(), kTrialMagic, sizeof kTrialMagic) != 0)
    throw Error(fmt::format("snapshot is not in the {} format", kTrialStateFormat));
  ByteReader r(bytes.subspan(sizeof kTrialMagic), kTrialStateFormat);
  TrialStateBytes parts;
  // Each section takes at least its 9-byte header.
  parts.sections.resize(r.bounded_count(9, "sections"));
  for (SnapshotSection& section : parts.sections) {
    const auto storage = r.get<std::uint8_t>();
    if (storage == kSectionEarlier) {
      section.earlier_tick = r.get<std::int64_t>();
      continue;
    }
    if (storage != kSectionHere)
      throw Error(fmt::format("{} snapshot: a section is stored in an unknown way ({})", kTrialStateFormat, storage));
    const auto size = r.get<std::uint64_t>();
    const std::span<const std::uint8_t> part = r.get_bytes(size);
    section.bytes.assign(part.begin(), part.end());
  }
  const auto engine_size = r.get<std::uint64_t>();
  parts.engine = r.get_bytes(engine_size);
  parts.trial_part = r.rest();
  return parts;
}
}  // namespace eti::recorder
