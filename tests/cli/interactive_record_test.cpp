// `eti record --input interactive` under Xvfb, driven by xdotool (#8 deliverable 7): the jaw is opened (Y held),
// the blade pushed into the mouth (W held 8 s), then Enter finishes. The log validates, replays bit for bit, gives
// features, and its laryngoscope stream moved straight along the blade's axis at the documented 20 mm/s for no
// longer than the key was held. Skipped without Xvfb / xdotool and under the sanitizers (a live, paced recording
// of a real scene).
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "eti/common/h5.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"
#include "xvfb.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using test::run_command;
using test::shell_quote;
using test::spawn;
using test::Xvfb;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

constexpr double kSpeed_m_per_s = 0.02;  // recorder/interactive_input.hpp: a held translation key
constexpr double kHoldForward_s = 8.0;
// The blade starts with its tip 30 mm outside the mouth on the oral axis (recorder/interactive_input.hpp).
constexpr double kTipOutside_m = 0.03;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

// The start of an xdotool script on `xvfb`: waits (up to a minute) for the `eti record` window, then a second more
// for it to draw, and leaves its id in $w.
std::string wait_for_window(const Xvfb& xvfb) {
  return fmt::format(
      "export DISPLAY={}; for i in $(seq 300); do w=$(xdotool search --name 'eti record' | head -n1); "
      "[ -n \"$w\" ] && break; sleep 0.2; done; sleep 1; ",
      xvfb.display());
}

// The test binary has no Eigen: a few 3-vector helpers.
using Vec = std::array<double, 3>;
Vec operator-(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec operator*(double s, const Vec& a) { return {s * a[0], s * a[1], s * a[2]}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec& a) { return std::sqrt(dot(a, a)); }
// +x of the frame whose orientation is the unit quaternion (w, x, y, z) at `q`.
Vec x_axis(const double* q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)};
}

std::vector<Vec> points(const std::vector<double>& flat) {
  std::vector<Vec> out;
  for (size_t i = 0; i + 2 < flat.size(); i += 3) out.push_back({flat[i], flat[i + 1], flat[i + 2]});
  return out;
}

TEST(InteractiveRecord, XdotoolKeysDriveTheBladeIntoTheMouthAndRecordANormalLog) {
  if (kSanitized) GTEST_SKIP() << "a live recording of the airway scene is too slow under the sanitizers";
  Xvfb xvfb;
  if (!xvfb.ready()) GTEST_SKIP() << "Xvfb or xdotool is not available here";
  test::TempDir dir;
  const fs::path log = dir / "interactive.h5";
  const std::string env = fmt::format("DISPLAY={} QT_QPA_PLATFORM=xcb ", xvfb.display());
  // xdotool without --window goes through XTEST: the server's keyboard state holds the key until keyup.
  const pid_t keys =
      spawn({"/bin/sh", "-c",
             fmt::format("{}xdotool mousemove --window $w 20 20; xdotool keydown y; sleep 1.5; xdotool keyup y; "
                         "xdotool keydown w; sleep {}; xdotool keyup w; sleep 0.5; xdotool key Return",
                         wait_for_window(xvfb), kHoldForward_s)});
  const auto recorded = run_command(env + "timeout 120 " +
                                    eti_command(fmt::format("record --scene term-coarse --input interactive --subject "
                                                            "keyboard --size 320x220 --fps 10 -o {}",
                                                            shell_quote(log.string()))));
  waitpid(keys, nullptr, 0);
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text << recorded.stdout_text;
  EXPECT_NE(recorded.stdout_text.find("interactive: "), std::string::npos) << recorded.stdout_text;

  const auto validated = run_command(eti_command("validate " + shell_quote(log.string())));
  EXPECT_EQ(validated.exit_status, 0) << validated.stdout_text << validated.stderr_text;
  const auto verified = run_command(eti_command("replay --verify " + shell_quote(log.string())));
  EXPECT_EQ(verified.exit_status, 0) << verified.stdout_text << verified.stderr_text;
  EXPECT_NE(verified.stdout_text.find("identical"), std::string::npos) << verified.stdout_text;
  const auto features = run_command(eti_command("features " + shell_quote(log.string())));
  EXPECT_EQ(features.exit_status, 0) << features.stderr_text;
  EXPECT_NE(features.stdout_text.find("keyboard"), std::string::npos) << features.stdout_text;

  h5::Handle file = h5::open_file_read(log);
  EXPECT_EQ(h5::read_string_attribute(h5::open_group(file.get(), "meta").get(), "input_source"),
            "interactive:keyboard");
  const auto position = points(h5::read_dataset<double>(file.get(), "inputs/scope_tracker/position_m"));
  const auto orientation = h5::read_dataset<double>(file.get(), "inputs/scope_tracker/orientation_wxyz");
  const auto device_time = h5::read_dataset<double>(file.get(), "inputs/scope_tracker/device_time_s");
  ASSERT_GT(position.size(), 100u);
  ASSERT_EQ(device_time.size(), position.size());
  // 120 Hz device clock, increasing.
  for (size_t i = 1; i < device_time.size(); ++i) ASSERT_NEAR(device_time[i] - device_time[i - 1], 1.0 / 120, 1e-9);
  // Only W moved the blade: straight along its own +x (its orientation never changed), never faster than 20 mm/s,
  // and in all for at most the 8 s the key was held (the source never runs ahead of the wall clock).
  const Vec axis = x_axis(orientation.data());
  const Vec moved = position.back() - position.front();
  EXPECT_NEAR(norm(moved - dot(moved, axis) * axis), 0.0, 1e-9);
  size_t full_steps = 0;
  for (size_t i = 1; i < position.size(); ++i) {
    const double step = norm(position[i] - position[i - 1]);
    EXPECT_LE(step, kSpeed_m_per_s / 120 + 1e-12);
    if (std::abs(step - kSpeed_m_per_s / 120) < 1e-9) ++full_steps;
  }
  for (size_t i = 0; i < orientation.size(); ++i) ASSERT_NEAR(orientation[i], orientation[i % 4], 1e-12);
  const double along_m = dot(moved, axis);
  // How far depends on how fast trial time ran against the wall (0.2x under load 5.6: 28 mm); at least a second of
  // full steps arrived.
  EXPECT_GT(full_steps, 120u) << "the held W key barely arrived: " << recorded.stdout_text;
  EXPECT_LE(along_m, kSpeed_m_per_s * (kHoldForward_s + 0.5));
  // The moving samples are full 20 mm/s steps (a partial step only where the key went down or up).
  EXPECT_NEAR(along_m, static_cast<double>(full_steps) * kSpeed_m_per_s / 120, 2.0 * kSpeed_m_per_s / 120);
  // The blade went into the mouth once its tip passed the mouth entry (on a loaded machine trial time runs slower
  // than the wall, so the 8 s of W may move it less; then it is still outside).
  const auto in_mouth = h5::read_dataset<std::uint8_t>(file.get(), "probes/blade_in_mouth");
  const int deepest = *std::max_element(in_mouth.begin(), in_mouth.end());
  if (along_m > kTipOutside_m + 0.005) {
    EXPECT_EQ(deepest, 1) << "moved " << along_m << " m";
  }
  if (along_m < kTipOutside_m - 0.005) {
    EXPECT_EQ(deepest, 0) << "moved " << along_m << " m";
  }
  if (std::abs(along_m - kTipOutside_m) <= 0.005)
    std::printf("the blade's tip ended within 5 mm of the mouth entry (%.1f mm moved): in-mouth not checked\n",
                1e3 * along_m);
  const auto kinematic =
      points(h5::read_dataset<double>(file.get(), "frames/instruments/laryngoscope/kinematic_position_m"));
  ASSERT_FALSE(kinematic.empty());
  EXPECT_GT(dot(kinematic.back() - kinematic.front(), axis), 0.5 * along_m);
  // Y opened the jaw.
  const auto jaw = h5::read_dataset<double>(file.get(), "frames/controls/jaw_angle_rad");
  EXPECT_GT(jaw.back(), jaw.front() + 0.05);
}

// q = a^-1 * b for unit quaternions (w, x, y, z): the rotation from a to b in a's frame.
std::array<double, 4> relative_rotation(const double* a, const double* b) {
  const double aw = a[0], ax = -a[1], ay = -a[2], az = -a[3];
  return {aw * b[0] - ax * b[1] - ay * b[2] - az * b[3], aw * b[1] + ax * b[0] + ay * b[3] - az * b[2],
          aw * b[2] - ax * b[3] + ay * b[0] + az * b[1], aw * b[3] + ax * b[2] - ay * b[1] + az * b[0]};
}

// The mouse in the same window: Tab twice (to the tube and back: a Tab lost to Qt's focus chain would leave the tube
// active and the blade unmoved), then wheel notches move the blade 1 mm each along its axis, and a right-button drag
// to the right yaws its tip right (about its own -z) by 2 mrad a pixel, and nothing else moves.
TEST(InteractiveRecord, XdotoolMouseWheelAndRightDragMoveAndTurnTheBlade) {
  if (kSanitized) GTEST_SKIP() << "a live recording of the airway scene is too slow under the sanitizers";
  Xvfb xvfb;
  if (!xvfb.ready()) GTEST_SKIP() << "Xvfb or xdotool is not available here";
  test::TempDir dir;
  const fs::path log = dir / "mouse.h5";
  const std::string env = fmt::format("DISPLAY={} QT_QPA_PLATFORM=xcb ", xvfb.display());
  const pid_t mouse = spawn(
      {"/bin/sh", "-c",
       fmt::format("{}xdotool mousemove --window $w 160 110; sleep 0.3; xdotool key Tab; sleep 0.3; "
                   "xdotool key Tab; sleep 0.3; for k in 1 2 3; do xdotool click 4; sleep 0.2; done; sleep 0.3; "
                   "xdotool mousedown 3; for k in $(seq 8); do xdotool mousemove_relative -- 5 0; sleep 0.05; done; "
                   "xdotool mouseup 3; sleep 0.5; xdotool key Return",
                   wait_for_window(xvfb))});
  const auto recorded = run_command(env + "timeout 120 " +
                                    eti_command(fmt::format("record --scene term-coarse --input interactive --subject "
                                                            "mouse --size 320x220 --fps 10 -o {}",
                                                            shell_quote(log.string()))));
  waitpid(mouse, nullptr, 0);
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text << recorded.stdout_text;
  const auto verified = run_command(eti_command("replay --verify " + shell_quote(log.string())));
  EXPECT_EQ(verified.exit_status, 0) << verified.stdout_text << verified.stderr_text;

  h5::Handle file = h5::open_file_read(log);
  const auto position = points(h5::read_dataset<double>(file.get(), "inputs/scope_tracker/position_m"));
  const auto orientation = h5::read_dataset<double>(file.get(), "inputs/scope_tracker/orientation_wxyz");
  ASSERT_GT(position.size(), 10u);
  // The wheel came first: the blade moved a whole number of millimetres along its starting axis, and only so.
  const Vec axis = x_axis(orientation.data());
  const Vec moved = position.back() - position.front();
  EXPECT_NEAR(norm(moved - dot(moved, axis) * axis), 0.0, 1e-12);
  const double notches = dot(moved, axis) / 1e-3;
  EXPECT_NEAR(notches, std::round(notches), 1e-9);
  EXPECT_GE(std::round(notches), 1.0) << "no wheel notch arrived";
  EXPECT_LE(std::round(notches), 3.0);
  // The drag turned it about its own z only, tip right (negative), by a whole number of pixels at 2 mrad each.
  const auto turn = relative_rotation(orientation.data(), orientation.data() + orientation.size() - 4);
  EXPECT_NEAR(turn[1], 0.0, 1e-12);
  EXPECT_NEAR(turn[2], 0.0, 1e-12);
  const double yaw_rad = 2 * std::atan2(turn[3], turn[0]);
  const double pixels = -yaw_rad / 2e-3;
  EXPECT_GE(pixels, 1.0 - 1e-9) << "no drag arrived";
  EXPECT_LE(pixels, 40.0 + 1e-9);
  EXPECT_NEAR(pixels, std::round(pixels), 1e-6);
}
// P pauses the trial clock: W held 1 s, P, 2 s paused (W held through the pause moves nothing), P, W up, Enter.
// The summary counts the pause; the trial ran shorter than the wall by the pause; the log verifies bit for bit and
// the blade moved no more than the W held outside the pause.
TEST(InteractiveRecord, PauseKeyStopsTheTrialClockAndTheLogStillVerifies) {
  if (kSanitized) GTEST_SKIP() << "a live recording of the airway scene is too slow under the sanitizers";
  Xvfb xvfb;
  if (!xvfb.ready()) GTEST_SKIP() << "Xvfb or xdotool is not available here";
  test::TempDir dir;
  const fs::path log = dir / "paused.h5";
  const std::string env = fmt::format("DISPLAY={} QT_QPA_PLATFORM=xcb ", xvfb.display());
  const pid_t keys = spawn({"/bin/sh", "-c",
                            fmt::format("{}xdotool mousemove --window $w 20 20; xdotool keydown w; sleep 1; "
                                        "xdotool key p; sleep 2; xdotool key p; xdotool keyup w; sleep 0.5; "
                                        "xdotool key Return",
                                        wait_for_window(xvfb))});
  const auto recorded = run_command(env + "timeout 120 " +
                                    eti_command(fmt::format("record --scene term-coarse --input interactive --subject "
                                                            "pause --size 320x220 -o {}",
                                                            shell_quote(log.string()))));
  waitpid(keys, nullptr, 0);
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text << recorded.stdout_text;
  const size_t at = recorded.stdout_text.find(" s paused");
  ASSERT_NE(at, std::string::npos) << recorded.stdout_text;
  const size_t from = recorded.stdout_text.rfind(' ', at - 1);
  const double paused_s = std::stod(recorded.stdout_text.substr(from + 1, at - from - 1));
  EXPECT_NEAR(paused_s, 2.0, 0.5) << recorded.stdout_text;
  const auto verified = run_command(eti_command("replay --verify " + shell_quote(log.string())));
  EXPECT_EQ(verified.exit_status, 0) << verified.stdout_text << verified.stderr_text;
  EXPECT_NE(verified.stdout_text.find("identical"), std::string::npos) << verified.stdout_text;
  h5::Handle file = h5::open_file_read(log);
  const auto position = points(h5::read_dataset<double>(file.get(), "inputs/scope_tracker/position_m"));
  ASSERT_GT(position.size(), 10u);
  // W was held 1 s before the pause (and a few ms after it): at most ~1.3 s of 20 mm/s, not the 3 s it was down.
  EXPECT_LE(norm(position.back() - position.front()), kSpeed_m_per_s * 1.3);
  EXPECT_GT(norm(position.back() - position.front()), 0.0) << "W moved nothing";
}
}  // namespace
}  // namespace eti
