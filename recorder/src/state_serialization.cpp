#include "eti/recorder/state_serialization.hpp"

#include <fmt/format.h>

#include <bit>
#include <cstring>

#include "eti/common/error.hpp"

namespace eti::recorder {
namespace {
static_assert(std::endian::native == std::endian::little, "eti-state-1 is little-endian; add byte swapping");
constexpr char kMagic[12] = "eti-state-1";

class Writer {
 public:
  template <class T>
  void put(T value) {
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(&value);
    out.insert(out.end(), bytes, bytes + sizeof(T));
  }
  void put_vectors(const std::vector<Eigen::Vector3d>& values) {
    put<std::uint64_t>(values.size());
    for (const auto& v : values) put_doubles({v.x(), v.y(), v.z()});
  }
  void put_quaternion(const Eigen::Quaterniond& q) { put_doubles({q.w(), q.x(), q.y(), q.z()}); }
  void put_doubles(std::initializer_list<double> values) {
    for (double v : values) put(v);
  }
  void put_list(const std::vector<double>& values) {
    put<std::uint64_t>(values.size());
    for (double v : values) put(v);
  }
  std::vector<std::uint8_t> out;
};

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  template <class T>
  T get() {
    if (bytes_.size() - offset_ < sizeof(T))
      throw Error(fmt::format("eti-state-1 snapshot is truncated at byte {} of {}", offset_, bytes_.size()));
    T value;
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::uint64_t count(std::uint64_t expected, const char* what) {
    const auto n = get<std::uint64_t>();
    if (n != expected) throw Error(fmt::format("eti-state-1 snapshot has {} {}, the model {}", n, what, expected));
    return n;
  }
  Eigen::Vector3d vector() {
    const double x = get<double>(), y = get<double>(), z = get<double>();
    return {x, y, z};
  }
  Eigen::Quaterniond quaternion() {
    const double w = get<double>(), x = get<double>(), y = get<double>(), z = get<double>();
    return Eigen::Quaterniond(w, x, y, z);
  }
  void list(std::vector<double>& values, std::uint64_t expected, const char* what) {
    values.resize(count(expected, what));
    for (double& v : values) v = get<double>();
  }
  bool at_end() const { return offset_ == bytes_.size(); }
  size_t offset() const { return offset_; }

 private:
  std::span<const std::uint8_t> bytes_;
  size_t offset_ = 0;
};
}  // namespace

std::vector<std::uint8_t> serialize_state(const sim::State& state) {
  Writer w;
  w.out.insert(w.out.end(), kMagic, kMagic + sizeof kMagic);
  w.put(state.time_s);
  w.put<std::uint64_t>(state.frame);
  w.put<std::uint64_t>(state.rng_state);
  w.put(static_cast<std::uint8_t>(state.status));
  w.put_vectors(state.positions_m);
  w.put_vectors(state.velocities_m_per_s);
  w.put<std::uint64_t>(state.frame_poses.size());
  for (const auto& pose : state.frame_poses) {
    w.put_doubles({pose.position.x(), pose.position.y(), pose.position.z()});
    w.put_quaternion(pose.orientation);
  }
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
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw Error("snapshot is not in the eti-state-1 format");
  Reader r(bytes.subspan(sizeof kMagic));
  sim::State state = sim::initial_state(model);
  state.time_s = r.get<double>();
  state.frame = r.get<std::uint64_t>();
  state.rng_state = r.get<std::uint64_t>();
  const auto status = r.get<std::uint8_t>();
  if (status > static_cast<std::uint8_t>(sim::SolverStatus::inverted_cluster))
    throw Error(fmt::format("eti-state-1 snapshot has an unknown solver status {}", status));
  state.status = static_cast<sim::SolverStatus>(status);
  const size_t particles = model.particle_count();
  state.positions_m.resize(r.count(particles, "positions"));
  for (auto& p : state.positions_m) p = r.vector();
  state.velocities_m_per_s.resize(r.count(particles, "velocities"));
  for (auto& v : state.velocities_m_per_s) v = r.vector();
  state.frame_poses.resize(r.count(model.initial_frame_poses.size(), "frame poses"));
  for (auto& pose : state.frame_poses) {
    pose.position = r.vector();
    pose.orientation = r.quaternion();
  }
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
  if (failure_size > bytes.size()) throw Error("eti-state-1 snapshot is truncated in its failure text");
  state.failure.resize(failure_size);
  for (char& c : state.failure) c = static_cast<char>(r.get<std::uint8_t>());
  if (!r.at_end()) throw Error("eti-state-1 snapshot has trailing bytes");
  return state;
}
}  // namespace eti::recorder
