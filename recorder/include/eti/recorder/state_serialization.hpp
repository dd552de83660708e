#pragma once
// State snapshots in the format "eti-state-1": the physical (hashed) part of a sim::State as little-endian bytes,
// so a replay can start from a snapshot and continue bit for bit as the recording did.
//
// Layout: the 12 bytes "eti-state-1\0", then time_s (f64), frame (u64), rng_state (u64), status (u8), then
// length-prefixed (u64 count) arrays: positions (3 f64 each), velocities (3 f64), frame poses (position 3 f64 +
// quaternion w,x,y,z 4 f64), cluster rotations (w,x,y,z), distance / attachment / bending / frame-attachment
// multipliers (f64), particle activity flags (u8), emitter counters (requested, emitted, dropped, removed as u64,
// active as i32), removed fluid particles (u64), and the failure text (u64 length + bytes).
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"

namespace eti::recorder {

inline constexpr std::string_view kStateFormat = "eti-state-1";

std::vector<std::uint8_t> serialize_state(const sim::State& state);

/// Rebuilds a State for `model` from serialize_state() bytes. Throws eti::Error when the bytes are not eti-state-1,
/// are truncated, or do not fit the model (particle, frame, cluster or constraint counts).
sim::State deserialize_state(const sim::Model& model, std::span<const std::uint8_t> bytes);
}  // namespace eti::recorder
