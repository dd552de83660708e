#pragma once
// A TrialState as the bytes of a trial snapshot (format eti-trial-state-1, state_serialization.hpp): the engine part,
// then the scene's trial part.
//
// An ETI scene's trial part, little-endian: hand controls (head, jaw, table angles f64; head, jaw, table stick moving
// u8; suction on u8), ETT placed (u8), the previous frame's probes (u64 count, then per probe a u64 width and its f64
// values; count 0 before the first frame), virtual coupling (u8), and with virtual coupling: proxy placed (u8),
// previous haptic interface point (3 f64), next haptic tick (u64), the haptic loop's physics snapshot (frame u64, time
// f64, proxy position, proxy velocity, soft force 3 f64 each, valid u8), soft-force rest positions (u64 count, then
// per coordinate its f64 bits XOR those of the engine part's position, u64), the rigid layer (proxy transform 12 f32:
// basis row-major then origin; linear and angular velocity 3 f32 each; kinematic previous, current, target and last
// non-colliding poses, each position 3 f64 + quaternion w,x,y,z 4 f64; kinematic velocity 3 f64; Bullet steps u64),
// the skinned collision meshes' cluster frames at their last refit (u64 mesh count; per mesh u64 count, poses as
// above), and the last measured ETT tip (have u8, position 3 f64, time f64).
//
// The capsule-pusher scene's trial part: whether the blade touched the block in the last frame (u8: 0 no, 1 yes, 2
// before any frame).
//
// Every trial restores from any of its snapshots: restore_trial(model, snapshot_trial(model, state)) == state.
#include <cstdint>
#include <span>
#include <vector>

#include "eti/trial/trial_model.hpp"
#include "eti/trial/trial_state.hpp"

namespace eti::recorder {
std::vector<std::uint8_t> snapshot_trial(const trial::TrialModel& model, const trial::TrialState& state);
/// The state snapshot_trial() wrote. Throws eti::Error when the bytes do not fit the model (another scene, another
/// laryngoscope coupling, probes of other widths, truncated or trailing bytes).
trial::TrialState restore_trial(const trial::TrialModel& model, std::span<const std::uint8_t> bytes);
}  // namespace eti::recorder
