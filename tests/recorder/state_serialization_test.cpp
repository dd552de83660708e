// eti-state-2 snapshots: a round trip reproduces state_hash bit for bit, and a run continued from the restored
// state stays identical to the original run frame by frame. Bad bytes are errors.
#include "eti/recorder/state_serialization.hpp"

#include <gtest/gtest.h>

#include "eti/common/error.hpp"
#include "pusher_input.hpp"

namespace eti {
namespace {
using recorder::deserialize_state;
using recorder::serialize_state;

TEST(StateSerialization, RoundTripKeepsTheHashAndTheFuture) {
  auto original = recorder::make_capsule_pusher(recorder::capsule_pusher_scene_text(6, 4, 3));
  original->bind_sensors({{"pusher", "em_tracker", 120.0, {}}});
  recorder::FrameRecord previous;
  for (int frame = 0; frame < 90; ++frame) previous = test::advance_scripted(*original);
  ASSERT_GT(previous.probes[1][0], 0.0) << "the capsule touches the block by frame 90, so the state is non-trivial";

  const std::vector<std::uint8_t> bytes = serialize_state(original->model(), original->state());
  auto restored = recorder::make_capsule_pusher(recorder::capsule_pusher_scene_text(6, 4, 3));
  restored->bind_sensors({{"pusher", "em_tracker", 120.0, {}}});
  restored->restore(original->snapshot());
  EXPECT_EQ(sim::state_hash(restored->state()), sim::state_hash(original->state()));
  EXPECT_EQ(serialize_state(restored->model(), restored->state()), bytes);
  EXPECT_EQ(restored->snapshot(), original->snapshot());

  recorder::FrameRecord previous_restored = previous;
  for (int frame = 0; frame < 60; ++frame) {
    previous = test::advance_scripted(*original);
    previous_restored = test::advance_scripted(*restored);
    ASSERT_EQ(previous_restored.state_hash, previous.state_hash) << "frame " << previous.tick;
    ASSERT_EQ(previous_restored.probes, previous.probes) << "frame " << previous.tick;
  }
}

TEST(StateSerialization, RejectsBytesThatDoNotFit) {
  auto small = recorder::make_capsule_pusher(recorder::capsule_pusher_scene_text(2, 2, 1));
  auto large = recorder::make_capsule_pusher(recorder::capsule_pusher_scene_text(3, 2, 1));
  const auto bytes = serialize_state(small->model(), small->state());
  try {
    deserialize_state(large->model(), bytes);
    FAIL() << "a 4-particle snapshot fitted a 6-particle model";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "eti-state-2 snapshot has 4 positions, the model 6");
  }
  const std::span<const std::uint8_t> truncated(bytes.data(), bytes.size() - 5);
  EXPECT_THROW(deserialize_state(small->model(), truncated), Error);
  std::vector<std::uint8_t> wrong_magic = bytes;
  wrong_magic[4] = 'X';
  EXPECT_THROW(deserialize_state(small->model(), wrong_magic), Error);
  std::vector<std::uint8_t> trailing = bytes;
  trailing.push_back(0);
  EXPECT_THROW(deserialize_state(small->model(), trailing), Error);
}
}  // namespace
}  // namespace eti
