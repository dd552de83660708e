#include <gtest/gtest.h>

#include <cstring>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/interaction/haptic_force.hpp"
#include "eti/interaction/haptic_loop.hpp"
#include "eti/interaction/rigid_layer.hpp"
#include "instrument_fixture.hpp"

namespace ei = eti::interaction;
using ei::testing::pose_at;

namespace {
eti::sim::Contact contact(std::int32_t particle, std::int32_t shape) {
  eti::sim::Contact c;
  c.particle = particle;
  c.shape = shape;
  return c;
}
}  // namespace

TEST(HapticForce, RigidForceIsEquation31) {
  const ei::RigidForceGains gains{250.0, 2.0};
  const Eigen::Vector3d f =
      ei::rigid_force_N(gains, Eigen::Vector3d(0.010, 0.002, -0.004), Eigen::Vector3d(0.004, 0.002, 0.0),
                        Eigen::Vector3d(0.1, 0.0, 0.0), Eigen::Vector3d(0.0, 0.3, 0.0));
  // The force on the device: 250 * (0.006, 0, -0.004) + 2 * (0.1, -0.3, 0)
  EXPECT_NEAR(f.x(), 1.5 + 0.2, 1e-12);
  EXPECT_NEAR(f.y(), -0.6, 1e-12);
  EXPECT_NEAR(f.z(), -1.0, 1e-12);
}

TEST(HapticForce, SoftForceAveragesPerTissueThenOverTissues) {
  // Particles: 0, 1 tongue (mu 100 N/m); 2 body (mu 50 N/m); 3 body but touching a non-instrument shape; 4 not a
  // tissue.
  ei::SoftTissueForce soft({0, 0, 1, 1, -1}, {100.0, 50.0}, {3, 5});
  std::vector<Eigen::Vector3d> rest(5, Eigen::Vector3d::Zero());
  soft.reset_rest_positions(rest);
  std::vector<Eigen::Vector3d> now = rest;
  now[0] = Eigen::Vector3d(-0.001, 0, 0);
  now[1] = Eigen::Vector3d(-0.003, 0, 0);
  now[2] = Eigen::Vector3d(0, -0.004, 0);
  now[3] = Eigen::Vector3d(0, 0, 1.0);
  now[4] = Eigen::Vector3d(0, 0, -1.0);
  // Particle 2 touches two instrument shapes: it counts once.
  const std::vector<eti::sim::Contact> contacts = {contact(0, 3), contact(1, 5), contact(2, 3),
                                                   contact(2, 5), contact(3, 9), contact(4, 3)};
  const Eigen::Vector3d f = soft.force_N(contacts, now);
  // tongue: 100 * mean((0.001,0,0), (0.003,0,0)) = (0.2, 0, 0); body: 50 * (0, 0.004, 0) = (0, 0.2, 0); mean of two.
  EXPECT_NEAR(f.x(), 0.1, 1e-12);
  EXPECT_NEAR(f.y(), 0.1, 1e-12);
  EXPECT_NEAR(f.z(), 0.0, 1e-15);
  // One tissue alone is not averaged with absent ones.
  const std::vector<eti::sim::Contact> tongue_only = {contact(0, 3)};
  EXPECT_NEAR(soft.force_N(tongue_only, now).x(), 0.1, 1e-12);
  // A tissue measured elsewhere (the gums: 0.9 N along z) is a third term of the average, and alone it is the force.
  const std::vector<Eigen::Vector3d> gums = {Eigen::Vector3d(0, 0, 0.9)};
  const Eigen::Vector3d with_gums = soft.force_N(contacts, now, gums);
  EXPECT_NEAR(with_gums.x(), 0.2 / 3.0, 1e-12);
  EXPECT_NEAR(with_gums.y(), 0.2 / 3.0, 1e-12);
  EXPECT_NEAR(with_gums.z(), 0.3, 1e-12);
  EXPECT_EQ(soft.force_N({}, now, gums), gums[0]);
  // After a head / jaw / table adjustment the current positions become the rest positions: no force.
  soft.reset_rest_positions(now);
  EXPECT_EQ(soft.force_N(contacts, now), Eigen::Vector3d::Zero());
  EXPECT_EQ(soft.force_N({}, now), Eigen::Vector3d::Zero());
  EXPECT_THROW(ei::SoftTissueForce({0, 2}, {1.0}, {}), eti::Error);
  EXPECT_THROW(ei::SoftTissueForce({0}, {-1.0}, {}), eti::Error);
  EXPECT_THROW(soft.reset_rest_positions(std::span(now).first(2)), eti::Error);
}

TEST(LatestValue, ReaderSeesWholeSnapshotsInOrderWithoutBlocking) {
  struct Pair {
    std::uint64_t a = 0, b = 0;
  };
  ei::LatestValue<Pair> channel;
  constexpr std::uint64_t last = 200000;
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= last; ++i) channel.publish({i, 3 * i});
  });
  std::uint64_t previous = 0, torn = 0, backwards = 0;
  while (previous < last) {
    const Pair value = channel.read();
    if (value.b != 3 * value.a) ++torn;
    if (value.a < previous) ++backwards;
    previous = value.a;
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(channel.read().a, last);
}

namespace {
// Offline trial: the laryngoscope pressed into bone while the HIP follows the kinematic path; returns the force
// stream of the lock-step haptic loop.
std::vector<ei::HapticTick> offline_force_stream() {
  ei::Pose device_to_world = pose_at(Eigen::Vector3d(0.1, -0.2, 0.3));
  device_to_world.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()));
  auto hip_world = [](double t) { return Eigen::Vector3d(0.0, 0.02 - 0.05 * t, 0.0); };
  ei::LoggingDevice device([&](double t) {
    ei::DeviceState state;
    state.position_m = device_to_world.inverse_apply(hip_world(t));
    state.velocity_m_per_s = device_to_world.inverse_rotate(Eigen::Vector3d(0, -0.05, 0));
    return state;
  });
  ei::RigidLayer layer(ei::testing::laryngoscope_capsules(), {}, pose_at(hip_world(0)));
  layer.add_static_mesh(ei::testing::bone_block(), ei::MeshRole::blocking, "bones");
  ei::LockstepHaptics haptics(device, {300.0, 1.0});
  const double frame_s = 1.0 / 60.0;
  // The ticks in (t_{n-1}, t_n] run while physics computes frame n, so they see frame n-1's snapshot.
  ei::PhysicsSnapshot snapshot = ei::make_snapshot(0, 0.0, layer, Eigen::Vector3d::Zero(), device_to_world);
  for (int frame = 1; frame <= 60; ++frame) {
    const double t = frame * frame_s;
    haptics.run_until(t, snapshot);
    layer.set_kinematic_target(pose_at(hip_world(t)));
    layer.step(frame_s);
    snapshot = ei::make_snapshot(static_cast<std::uint64_t>(frame), t, layer, Eigen::Vector3d(0.01 * frame, 0, 0),
                                 device_to_world);
  }
  return device.log();
}
}  // namespace

TEST(Haptics, OfflineStreamIsBitIdenticalAcrossRuns) {
  const auto first = offline_force_stream();
  const auto second = offline_force_stream();
  ASSERT_EQ(first.size(), 1000u);  // 1 s at 1 kHz
  ASSERT_EQ(second.size(), first.size());
  EXPECT_EQ(std::memcmp(first.data(), second.data(), first.size() * sizeof(ei::HapticTick)), 0);
  EXPECT_DOUBLE_EQ(first.front().time_s, 0.001);
  EXPECT_DOUBLE_EQ(first.back().time_s, 1.0);
  const ei::Pose device_to_world = [] {
    ei::Pose p = pose_at(Eigen::Vector3d(0.1, -0.2, 0.3));
    p.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()));
    return p;
  }();
  // Tick 6 (t = 6 ms) sees the initial snapshot: proxy at rest at the HIP's start, HIP 0.3 mm lower moving down at
  // 5 cm/s: the spring and the damper both resist the HIP's motion, f = 300 * 0.0003 + 1 * 0.05 = 0.14 N upwards
  // (world), no soft force yet.
  const Eigen::Vector3d early_world = device_to_world.rotate(first[5].force_N);
  EXPECT_NEAR(early_world.y(), 0.14, 1e-5);
  EXPECT_NEAR(early_world.x(), 0.0, 1e-5);
  EXPECT_EQ(first[5].force_soft_N, Eigen::Vector3d::Zero());
  // Later the proxy rests on the bone (its origin 4 mm above the surface, the blade's radius, sunk by at most the
  // allowed 1 mm) while the HIP sinks to 3 cm below it at 5 cm/s: f = k_s * 3.4 cm + k_d * 5 cm/s upwards.
  const Eigen::Vector3d final_rigid_world = device_to_world.rotate(first.back().force_rigid_N);
  EXPECT_NEAR(final_rigid_world.y(), 300.0 * 0.034 + 1.0 * 0.05, 300.0 * 0.001);
  // Frame 59's soft force (0.59 N along world x) reaches the last ticks.
  EXPECT_NEAR(device_to_world.rotate(first.back().force_soft_N).x(), 0.59, 1e-12);
  for (const auto& tick : first) EXPECT_EQ(tick.force_N, tick.force_rigid_N + tick.force_soft_N);
}

TEST(Haptics, LiveLoopTicksOnItsOwnThreadWithTheNewestSnapshot) {
  ei::LatestValue<ei::PhysicsSnapshot> snapshots;
  ei::LoggingDevice device([](double) { return ei::DeviceState{}; });
  ei::LiveHapticLoop loop(device, snapshots, {100.0, 0.0});
  loop.start();
  ei::PhysicsSnapshot snapshot;
  snapshot.valid = true;
  snapshot.proxy_position_m = Eigen::Vector3d(0.01, 0, 0);
  snapshot.soft_force_N = Eigen::Vector3d(0, 0.5, 0);
  snapshots.publish(snapshot);
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  loop.stop();
  loop.stop();
  const auto& log = device.log();
  ASSERT_GT(log.size(), 20u);  // ~60 ticks; loose so a loaded machine passes
  EXPECT_EQ(log.back().force_N, Eigen::Vector3d(1.0, 0.5, 0));
  const ei::LoopTimingStats stats = loop.timing();
  EXPECT_EQ(stats.ticks, log.size() - 1);
  EXPECT_GT(stats.period_p50_s, 0.0005);
}

TEST(Haptics, Percentile) {
  EXPECT_EQ(ei::percentile({5, 1, 4, 2, 3}, 50), 3);
  EXPECT_EQ(ei::percentile({5, 1, 4, 2, 3}, 100), 5);
  EXPECT_EQ(ei::percentile({5, 1, 4, 2, 3}, 0), 1);
  EXPECT_EQ(ei::percentile({}, 50), 0);
}
