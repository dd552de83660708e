#pragma once
// A TrialState as the bytes of a trial snapshot (format eti-trial-state-2, state_serialization.hpp): sections, the
// engine part, then the scene's trial part.
//
// An ETI scene with virtual coupling has sections: first the soft-force rest positions (u64 count, then per
// coordinate its f64 bits XOR those of the model's rest position, u64), then per skinned collision mesh its cluster
// frames at their last refit (u64 count, poses: position 3 f64 + quaternion w,x,y,z 4 f64). Its engine part writes
// the positions against those rest positions. Without virtual coupling there are no sections and the engine part's
// reference is the model's rest positions.
//
// An ETI scene's trial part, little-endian: hand controls (head, jaw, table angles f64; head, jaw, table stick moving
// u8; suction on u8), ETT placed (u8), the previous frame's probes (u64 count, then per probe a u64 width and its f64
// values; count 0 before the first frame), virtual coupling (u8), and with virtual coupling: proxy placed (u8),
// previous haptic interface point (3 f64), next haptic tick (u64), the haptic loop's physics snapshot (frame u64, time
// f64, proxy position, proxy velocity, soft force 3 f64 each, valid u8), the rigid layer (proxy transform 12 f32:
// basis row-major then origin; linear and angular velocity 3 f32 each; kinematic previous, current, target and last
// non-colliding poses, each as above; kinematic velocity 3 f64; Bullet steps u64), and the last measured ETT tip
// (have u8, position 3 f64, time f64).
//
// The capsule-pusher scene has no sections; its trial part is whether the blade touched the block in the last frame
// (u8: 0 no, 1 yes, 2 before any frame).
//
// Every trial restores from any of its snapshots, given the earlier ones a snapshot refers to:
// restore_trial(model, snapshot_trial(model, state)) == state.
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eti/schema/trial_log_reader.hpp"
#include "eti/trial/trial_model.hpp"
#include "eti/trial/trial_state.hpp"

namespace eti::recorder {
/// A snapshot that holds every section itself.
std::vector<std::uint8_t> snapshot_trial(const trial::TrialModel& model, const trial::TrialState& state);

/// The snapshots of one recording, in order: a section equal to the one the last snapshot stored is kept as a
/// reference to that snapshot (the rest positions change only when an adjustment ends).
class SnapshotEncoder {
 public:
  /// The snapshot of `state`, the state at the end of frame `tick`.
  std::vector<std::uint8_t> encode(const trial::TrialModel& model, const trial::TrialState& state, std::int64_t tick);

 private:
  struct Held {
    std::optional<std::int64_t> tick;
    std::vector<std::uint8_t> bytes;
  };
  std::vector<Held> held_;
};

/// The bytes of the same trial's snapshot of frame `tick`; throws eti::Error when there is none.
using EarlierSnapshot = std::function<std::vector<std::uint8_t>(std::int64_t tick)>;
/// The snapshots of a log (both must outlive the function).
EarlierSnapshot earlier_snapshots(const schema::TrialLogReader& file, const schema::SnapshotIndex& index);

/// The log's snapshot index when this eti reads its snapshots' format (kTrialStateFormat); else an empty index, with
/// the format the log names in `unread_format` (a log of another format replays from its first frame).
schema::SnapshotIndex restorable_snapshot_index(const schema::TrialLogReader& file, std::string& unread_format);

/// The state the snapshot holds. Throws eti::Error when the bytes do not fit the model (another scene, another
/// laryngoscope coupling, probes of other widths, truncated or trailing bytes) or refer to a snapshot `earlier` does
/// not give.
trial::TrialState restore_trial(const trial::TrialModel& model, std::span<const std::uint8_t> bytes,
                                const EarlierSnapshot& earlier = {});
}  // namespace eti::recorder
