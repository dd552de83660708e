#pragma once
// Trial snapshots in the format "eti-trial-state-1": the 18 bytes "eti-trial-state-1\0", the engine part's size
// (u64), the engine part (eti-state-2, below), then the scene's own trial part to the end (the trial::TrialState
// outside sim::State: hand controls, rigid layer, haptics; trial_snapshot.hpp gives its layout). A replay
// restores both and continues bit for bit.
//
// Engine snapshots in the format "eti-state-2": the physical (hashed) part of a sim::State as little-endian bytes,
// so a replay can start from a snapshot and continue bit for bit as the recording did.
//
// Layout: the 12 bytes "eti-state-2\0", then time_s (f64), frame (u64), rng_state (u64), status (u8), then
// length-prefixed (u64 count) arrays: positions (per coordinate its f64 bits XOR those of the model's rest
// position, as u64: exact, and mostly zero bytes for deflate), velocities (3 f64), frame poses
// (position 3 f64 + quaternion w,x,y,z 4 f64), cluster rotations (w,x,y,z), distance / attachment / bending /
// frame-attachment multipliers (f64), particle activity flags (u8), emitter counters (requested, emitted, dropped,
// removed as u64, active as i32), removed fluid particles (u64), and the failure text (u64 length + bytes).
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"

namespace eti::recorder {

inline constexpr std::string_view kStateFormat = "eti-state-2";
inline constexpr std::string_view kTrialStateFormat = "eti-trial-state-1";

std::vector<std::uint8_t> serialize_state(const sim::Model& model, const sim::State& state);

/// Rebuilds a State for `model` from serialize_state() bytes. Throws eti::Error when the bytes are not eti-state-2,
/// are truncated, or do not fit the model (particle, frame, cluster or constraint counts).
sim::State deserialize_state(const sim::Model& model, std::span<const std::uint8_t> bytes);

/// A trial snapshot of `engine` followed by `trial_part`.
std::vector<std::uint8_t> pack_trial_state(const sim::Model& model, const sim::State& engine,
                                           std::span<const std::uint8_t> trial_part);

struct TrialStateParts {
  sim::State engine;
  std::span<const std::uint8_t> trial_part;  // a view into the unpacked bytes
};
/// Splits pack_trial_state() bytes; throws eti::Error when they are not eti-trial-state-1 or the engine part does
/// not fit `model` (see deserialize_state).
TrialStateParts unpack_trial_state(const sim::Model& model, std::span<const std::uint8_t> bytes);
}  // namespace eti::recorder
