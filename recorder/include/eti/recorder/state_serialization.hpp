#pragma once
// Trial snapshots in the format "eti-trial-state-2": the 18 bytes "eti-trial-state-2\0"; the sections (u64 count,
// then per section u8 0 followed by its size (u64) and bytes, or u8 1 followed by the tick (i64) of an earlier
// snapshot of the same trial that holds the section's bytes); the engine part's size (u64) and the engine part
// (eti-state-2, below); then the scene's own trial part to the end. Sections are the large parts of the trial state
// that change rarely (trial_snapshot.hpp names them): a snapshot whose section equals the last one stored refers to
// it instead of repeating it. The trial part is the trial::TrialState outside sim::State (hand controls, rigid layer,
// haptics). A replay restores all of it and continues bit for bit.
//
// Engine snapshots in the format "eti-state-2": the physical (hashed) part of a sim::State as little-endian bytes,
// so a replay can start from a snapshot and continue bit for bit as the recording did.
//
// Layout: the 12 bytes "eti-state-2\0", then time_s (f64), frame (u64), rng_state (u64), status (u8), then
// length-prefixed (u64 count) arrays: positions (per coordinate its f64 bits XOR those of a reference position, as
// u64: exact, and mostly zero bytes for deflate; the reference is the model's rest position, or in a trial snapshot
// the one trial_snapshot.hpp names), velocities (3 f64), frame poses
// (position 3 f64 + quaternion w,x,y,z 4 f64), cluster rotations (w,x,y,z), distance / attachment / bending /
// frame-attachment multipliers (f64), particle activity flags (u8), emitter counters (requested, emitted, dropped,
// removed as u64, active as i32), removed fluid particles (u64), and the failure text (u64 length + bytes).
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"

namespace eti::recorder {

inline constexpr std::string_view kStateFormat = "eti-state-2";
inline constexpr std::string_view kTrialStateFormat = "eti-trial-state-2";

/// Positions XOR the model's rest positions.
std::vector<std::uint8_t> serialize_state(const sim::Model& model, const sim::State& state);
/// Positions XOR `reference_positions_m` (one per particle).
std::vector<std::uint8_t> serialize_state(const sim::Model& model, const sim::State& state,
                                          const std::vector<Eigen::Vector3d>& reference_positions_m);

/// Rebuilds a State for `model` from serialize_state() bytes. Throws eti::Error when the bytes are not eti-state-2,
/// are truncated, or do not fit the model (particle, frame, cluster or constraint counts).
sim::State deserialize_state(const sim::Model& model, std::span<const std::uint8_t> bytes);
/// The same for bytes written against `reference_positions_m`.
sim::State deserialize_state(const sim::Model& model, std::span<const std::uint8_t> bytes,
                             const std::vector<Eigen::Vector3d>& reference_positions_m);

/// A trial snapshot's section: its bytes, or the tick of the earlier snapshot holding them.
struct SnapshotSection {
  std::vector<std::uint8_t> bytes;
  std::optional<std::int64_t> earlier_tick;
};
/// A trial snapshot's parts; the engine part and the trial part view the packed bytes (or the caller's buffers).
struct TrialStateBytes {
  std::vector<SnapshotSection> sections;
  std::span<const std::uint8_t> engine;
  std::span<const std::uint8_t> trial_part;
};
std::vector<std::uint8_t> pack_trial_state(const TrialStateBytes& parts);
/// Splits pack_trial_state() bytes; throws eti::Error when they are not eti-trial-state-2 or are truncated.
TrialStateBytes unpack_trial_state(std::span<const std::uint8_t> bytes);
}  // namespace eti::recorder
