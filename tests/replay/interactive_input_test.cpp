// The interactive source's key -> pose mapping (recorder/interactive_input.hpp): held keys move the active
// instrument at the documented rates in its own frame, the sticks and the trigger follow their keys, Tab switches the
// instrument, Enter finishes; the samples come at the device rates with increasing device time.
#include "eti/recorder/interactive_input.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <thread>

#include "eti/common/error.hpp"

namespace eti::recorder {
namespace {
using geometry::Pose;

Pose tilted_start() {
  Pose pose;
  pose.position = Eigen::Vector3d(0.01, -0.02, 0.03);
  pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  return pose;
}

InteractiveStart start_poses() {
  InteractiveStart start;
  start.scope = tilted_start();
  start.ett.position = Eigen::Vector3d(-0.1, 0, 0.05);
  return start;
}

double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

TEST(InteractiveMotion, HeldForwardKeyMovesTheBladeAlongItsAxisAtTheDocumentedSpeed) {
  const Pose start = tilted_start();
  InteractiveMotion motion(start, Pose{});
  const int keys[] = {'w'};
  motion.set_held_keys(keys);
  for (int i = 0; i < 120; ++i) motion.advance(1.0 / 120.0);  // 1 s at the tracker rate
  const Eigen::Vector3d moved = motion.scope_pose().position - start.position;
  const Eigen::Vector3d expected = start.rotate(Eigen::Vector3d::UnitX()) * 0.02;  // 20 mm/s
  EXPECT_NEAR((moved - expected).norm(), 0.0, 1e-9);
  EXPECT_NEAR(angle_between(motion.scope_pose().orientation, start.orientation), 0.0, 1e-9);
  EXPECT_EQ(motion.ett_pose().position, Eigen::Vector3d::Zero());  // the other instrument stays
}

TEST(InteractiveMotion, EachTranslationKeyMovesAlongItsOwnAxis) {
  const Pose start = tilted_start();
  const std::pair<int, Eigen::Vector3d> cases[] = {{'s', -Eigen::Vector3d::UnitX()},
                                                   {'a', Eigen::Vector3d::UnitY()},
                                                   {'d', -Eigen::Vector3d::UnitY()},
                                                   {'r', Eigen::Vector3d::UnitZ()},
                                                   {'f', -Eigen::Vector3d::UnitZ()}};
  for (const auto& [key, axis] : cases) {
    InteractiveMotion motion(start, Pose{}, {0.05, 0.5});
    const int keys[] = {key};
    motion.set_held_keys(keys);
    motion.advance(0.5);
    const Eigen::Vector3d moved = motion.scope_pose().position - start.position;
    EXPECT_NEAR((moved - start.rotate(axis) * 0.025).norm(), 0.0, 1e-12) << static_cast<char>(key);
  }
}

TEST(InteractiveMotion, RotationKeysTurnAtTheDocumentedRateAboutTheInstrumentAxes) {
  const Pose start = tilted_start();
  // i: tip up (toward the handle, +z), k: down, j: tip left (+y), l: right, q / e: roll about x.
  const std::pair<int, Eigen::Vector3d> cases[] = {{'i', -Eigen::Vector3d::UnitY()}, {'k', Eigen::Vector3d::UnitY()},
                                                   {'j', Eigen::Vector3d::UnitZ()},  {'l', -Eigen::Vector3d::UnitZ()},
                                                   {'q', -Eigen::Vector3d::UnitX()}, {'e', Eigen::Vector3d::UnitX()}};
  for (const auto& [key, axis] : cases) {
    InteractiveMotion motion(start, Pose{});
    const int keys[] = {key};
    motion.set_held_keys(keys);
    for (int i = 0; i < 90; ++i) motion.advance(1.0 / 90.0);  // 1 s
    const Eigen::Quaterniond expected = start.orientation * Eigen::Quaterniond(Eigen::AngleAxisd(0.5, axis));
    EXPECT_NEAR(angle_between(motion.scope_pose().orientation, expected), 0.0, 1e-9) << static_cast<char>(key);
    EXPECT_NEAR(angle_between(motion.scope_pose().orientation, start.orientation), 0.5, 1e-9);
    EXPECT_NEAR((motion.scope_pose().position - start.position).norm(), 0.0, 1e-15);  // turns about its origin
  }
  // Tip up really lifts the tip: +x turns toward +z of the instrument.
  InteractiveMotion motion(Pose{}, Pose{});
  const int up[] = {'i'};
  motion.set_held_keys(up);
  motion.advance(0.2);
  EXPECT_GT(motion.scope_pose().rotate(Eigen::Vector3d::UnitX()).z(), 0.09);
}

TEST(InteractiveMotion, TabSwitchesToTheTubeAndEnterFinishes) {
  InteractiveMotion motion(Pose{}, Pose{});
  EXPECT_EQ(motion.active(), InteractiveInstrument::laryngoscope);
  EXPECT_TRUE(motion.press(kKeyTab));
  EXPECT_EQ(motion.active(), InteractiveInstrument::ett);
  const int keys[] = {'w', 'a'};
  motion.set_held_keys(keys);
  motion.advance(2.0);
  EXPECT_NEAR((motion.ett_pose().position - Eigen::Vector3d(0.04, 0.04, 0)).norm(), 0.0, 1e-12);
  EXPECT_EQ(motion.scope_pose().position, Eigen::Vector3d::Zero());
  EXPECT_FALSE(motion.press('x'));
  EXPECT_FALSE(motion.finished());
  EXPECT_TRUE(motion.press(kKeyEnter));
  EXPECT_TRUE(motion.finished());
}

TEST(InteractiveMotion, HandControllerKeysSetSticksAndTrigger) {
  InteractiveMotion motion(Pose{}, Pose{});
  EXPECT_EQ(motion.activation(), (std::array<double, 4>{0, 0, 0, 0}));
  const int keys[] = {'t', 'h', 'b', ' ', 'w'};
  motion.set_held_keys(keys);
  EXPECT_EQ(motion.activation(), (std::array<double, 4>{1, -1, 1, 1}));
  const int opposite[] = {'g', 'y', 'n', 't'};  // head up and down together: rest
  motion.set_held_keys(opposite);
  EXPECT_EQ(motion.activation(), (std::array<double, 4>{0, 1, -1, 0}));
  motion.set_held_keys({});
  EXPECT_EQ(motion.activation(), (std::array<double, 4>{0, 0, 0, 0}));
}

TEST(InteractiveMotion, RefusesBadRatesAndSteps) {
  EXPECT_THROW(InteractiveMotion(Pose{}, Pose{}, {0.0, 0.5}), Error);
  EXPECT_THROW(InteractiveMotion(Pose{}, Pose{}, {0.02, std::nan("")}), Error);
  InteractiveMotion motion(Pose{}, Pose{});
  EXPECT_THROW(motion.advance(-0.1), Error);
}

// The mouse moves what the keys move, by the documented amounts: 0.1 mm/px (left drag), 2 mrad/px (right drag),
// 1 mm a wheel notch. Each case equals its key held for the time that gives the same distance or angle.
TEST(InteractiveMotion, MouseDragsAndWheelMoveTheActiveInstrumentAsTheirKeysDo) {
  const Pose start = tilted_start();
  struct Case {
    double dx_px, dy_px;
    bool turn;
    double wheel;
    int key;
    double held_s;
  };
  const Case cases[] = {
      {100, 0, false, 0, 'd', 0.5},  // 10 mm right = D (20 mm/s) for 0.5 s
      {0, 50, false, 0, 'f', 0.25},  // 5 mm down = F for 0.25 s
      {-40, 0, false, 0, 'a', 0.2},  // 4 mm left = A for 0.2 s
      {100, 0, true, 0, 'l', 0.4},   // yaw tip right 0.2 rad = L (0.5 rad/s) for 0.4 s
      {0, 100, true, 0, 'k', 0.4},   // pitch tip down 0.2 rad = K for 0.4 s
      {0, -25, true, 0, 'i', 0.1},   // pitch tip up 0.05 rad = I for 0.1 s
      {0, 0, false, 3, 'w', 0.15},   // 3 notches forward = W for 0.15 s
      {0, 0, false, -2, 's', 0.1},   // 2 notches back = S for 0.1 s
  };
  for (const Case& c : cases) {
    InteractiveMotion by_mouse(start, Pose{}), by_key(start, Pose{});
    by_mouse.drag(c.dx_px, c.dy_px, c.turn);
    by_mouse.wheel(c.wheel);
    const int keys[] = {c.key};
    by_key.set_held_keys(keys);
    by_key.advance(c.held_s);
    EXPECT_NEAR((by_mouse.scope_pose().position - by_key.scope_pose().position).norm(), 0.0, 1e-12)
        << static_cast<char>(c.key);
    EXPECT_NEAR(angle_between(by_mouse.scope_pose().orientation, by_key.scope_pose().orientation), 0.0, 1e-12)
        << static_cast<char>(c.key);
    EXPECT_GT((by_mouse.scope_pose().position - start.position).norm() +
                  angle_between(by_mouse.scope_pose().orientation, start.orientation),
              1e-3);  // it did move
  }
  // The drag acts on the active instrument only: after Tab, the tube.
  InteractiveMotion motion(start, Pose{});
  motion.press(kKeyTab);
  motion.drag(0, -100, false);  // 10 mm up the tube's +z
  EXPECT_NEAR((motion.ett_pose().position - Eigen::Vector3d(0, 0, 0.01)).norm(), 0.0, 1e-15);
  EXPECT_EQ(motion.scope_pose().position, start.position);
  EXPECT_THROW(motion.drag(std::nan(""), 0, false), Error);
  EXPECT_THROW(motion.wheel(std::numeric_limits<double>::infinity()), Error);
}

TEST(InteractiveSource, ADragBetweenPollsIsInTheNextSamples) {
  InteractiveSourceOptions options;
  options.pace = false;
  const InteractiveStart start = start_poses();
  InteractiveSource source(start, options);
  std::vector<SensorSample> samples;
  ASSERT_TRUE(source.poll(0.1, samples));
  source.drag(0, 0, false);
  source.wheel(5);  // 5 mm forward
  samples.clear();
  ASSERT_TRUE(source.poll(0.2, samples));
  ASSERT_FALSE(samples.empty());
  for (const SensorSample& s : samples)
    if (s.sensor == 0) {
      const Eigen::Vector3d p(s.position_m[0], s.position_m[1], s.position_m[2]);
      EXPECT_NEAR((p - (start.scope.position + start.scope.rotate(Eigen::Vector3d::UnitX()) * 0.005)).norm(), 0.0,
                  1e-12);
    }
}

TEST(InteractiveSource, SamplesComeAtTheDeviceRatesWithIncreasingDeviceTimeAndCarryTheHeldMotion) {
  InteractiveSourceOptions options;
  options.pace = false;
  InteractiveSource source(start_poses(), options);
  ASSERT_EQ(source.sensors().size(), 3u);
  EXPECT_EQ(source.sensors()[0].rate_hz, 120.0);
  EXPECT_EQ(source.sensors()[1].rate_hz, 120.0);
  EXPECT_EQ(source.sensors()[2].rate_hz, 90.0);
  EXPECT_EQ(source.sensors()[2].kind, "hand_controller");
  EXPECT_EQ(source.sensors()[2].activation_names.size(), 4u);
  EXPECT_EQ(source.description(), "interactive:keyboard");
  const int keys[] = {'w', 'y'};
  source.set_held_keys(keys);
  std::vector<SensorSample> samples;
  const double dt = 1.0 / 60.0;
  for (int frame = 0; frame < 120; ++frame) ASSERT_TRUE(source.poll((frame + 1) * dt, samples));  // 2 s
  std::array<int, 3> count{0, 0, 0};
  std::array<double, 3> last_device{-1, -1, -1};
  double last_receive = -1;
  for (const SensorSample& s : samples) {
    ++count[s.sensor];
    EXPECT_GT(s.device_time_s, last_device[s.sensor]);
    EXPECT_GE(s.receive_time_s, last_receive);  // in receive order
    EXPECT_LE(s.receive_time_s, 2.0 + 1e-12);
    last_device[s.sensor] = s.device_time_s;
    last_receive = s.receive_time_s;
    if (s.sensor == 2) {
      EXPECT_EQ(s.activation, (std::vector<double>{0, 1, 0, 0}));
    }
  }
  // Samples at t = k / rate received 3 ms later, up to 2 s: k <= (2 - 0.003) * rate.
  EXPECT_EQ(count[0], 240);  // k = 0..239
  EXPECT_EQ(count[1], 240);
  EXPECT_EQ(count[2], 180);  // k = 0..179
  // Scope sample k is at k / 120 s: moved 20 mm/s times that along its axis; the tube held still.
  const InteractiveStart start = start_poses();
  for (const SensorSample& s : samples) {
    const double t = s.receive_time_s - 0.003;
    const Eigen::Vector3d p(s.position_m[0], s.position_m[1], s.position_m[2]);
    if (s.sensor == 0) {
      EXPECT_NEAR((p - (start.scope.position + start.scope.rotate(Eigen::Vector3d::UnitX()) * 0.02 * t)).norm(), 0.0,
                  1e-9);
      EXPECT_NEAR(s.device_time_s - 100.0, t, 1e-9);
    }
    if (s.sensor == 1) {
      EXPECT_NEAR((p - start.ett.position).norm(), 0.0, 1e-15);
    }
  }
  // Finish: the source hands out what is due and ends.
  EXPECT_TRUE(source.press(kKeyEnter));
  samples.clear();
  EXPECT_FALSE(source.poll(121 * dt, samples));
  EXPECT_FALSE(samples.empty());
  samples.clear();
  EXPECT_FALSE(source.poll(122 * dt, samples));
  EXPECT_TRUE(samples.empty());
}

TEST(InteractiveSource, PacesToWallTime) {
  InteractiveSource source(start_poses());
  EXPECT_TRUE(source.live());
  std::vector<SensorSample> samples;
  const auto start = std::chrono::steady_clock::now();
  source.poll(0.0, samples);
  source.poll(0.2, samples);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(wall_s, 0.2);
}
}  // namespace
}  // namespace eti::recorder

namespace eti::recorder {
namespace {
// Inputs posted from another thread, stamped with when they were read, on a paced source: W held from 0.1 s to
// 0.3 s of wall time moves the blade 20 mm/s for those 0.2 s (within a sample either side), and P pauses the trial
// clock: the 0.3 s paused step no frame (the poll returns only after the resume) and are left out of clock_s.
TEST(InteractiveSource, PostedInputsApplyAtTheTimeTheyWereReadAndPauseStopsTheTrialClock) {
  InteractiveSource source(start_poses());
  using Event = InteractiveEvent;
  using std::chrono::milliseconds;
  std::vector<SensorSample> samples;
  ASSERT_TRUE(source.poll(1.0 / 60, samples));  // starts the wall clock
  const auto t0 = std::chrono::steady_clock::now() - milliseconds(17);
  std::thread keyboard([&] {
    std::this_thread::sleep_until(t0 + milliseconds(100));
    source.post({Event::Kind::held, std::chrono::steady_clock::now(), 0, {'w'}, 0, 0});
    std::this_thread::sleep_until(t0 + milliseconds(300));
    source.post({Event::Kind::held, std::chrono::steady_clock::now(), 0, {}, 0, 0});
    source.post({Event::Kind::press, std::chrono::steady_clock::now(), kKeyPause, {}, 0, 0});
    std::this_thread::sleep_until(t0 + milliseconds(600));
    source.post({Event::Kind::press, std::chrono::steady_clock::now(), kKeyPause, {}, 0, 0});
  });
  for (int frame = 1; frame < 36; ++frame) ASSERT_TRUE(source.poll((frame + 1) / 60.0, samples));  // 0.6 s trial
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  keyboard.join();
  EXPECT_FALSE(source.paused());
  EXPECT_NEAR(source.paused_s(), 0.3, 0.03);
  EXPECT_GE(wall_s, 0.6 + 0.3 - 0.03) << "the paused interval stepped frames";
  ASSERT_TRUE(source.clock_s().has_value());
  EXPECT_NEAR(*source.clock_s(), 0.6, 0.05);  // the wall clock the frames' lag is measured on leaves the pause out
  double moved_m = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Constant(std::nan(""));
  for (const SensorSample& s : samples)
    if (s.sensor == 0) {
      const Eigen::Vector3d p(s.position_m[0], s.position_m[1], s.position_m[2]);
      if (std::isnan(first.x())) first = p;
      moved_m = (p - first).norm();
    }
  EXPECT_NEAR(moved_m, 0.02 * 0.2, 0.02 * 2.5 / 120) << "W held for 0.2 s of wall time";
}
}  // namespace
}  // namespace eti::recorder
