// The rating viewer in a real window under Xvfb: xdotool keys play, seek and give a rating that lands in the
// ratings file; in blind mode no subject id is among the texts drawn on screen; eti view's loop seeks, switches the
// layout and rates through the same window system; keys typed faster than the frames render all count (seeks, a
// comment, jumps), as does a click on the timeline; the live recording window gets every Tab. Skipped when Xvfb
// cannot start.
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <opencv2/highgui.hpp>
#include <thread>

#include "eti/replay/live_view.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/rating_session.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"
#include "xvfb.hpp"

namespace eti::render {
namespace {
namespace fs = std::filesystem;
using test::spawn;
using test::Xvfb;

// One X server for every test of the process: Qt keeps the X connection it opened first.
const Xvfb& shared_xvfb() {
  static const Xvfb xvfb;
  return xvfb;
}

TEST(RatingWindow, XdotoolKeysPlaySeekAndRateUnderXvfb) {
  const Xvfb& xvfb = shared_xvfb();
  if (!xvfb.ready()) GTEST_SKIP() << "Xvfb or xdotool is not available here";
  setenv("DISPLAY", xvfb.display().c_str(), 1);
  setenv("QT_QPA_PLATFORM", "xcb", 1);
  test::TempDir dir;
  fs::create_directories(dir / "cohort");
  test::MinimalLogOptions log;
  log.subject_id = "SECRET-SUBJECT";
  log.trial_id = "T-SECRET";
  test::write_minimal_trial_log(dir / "cohort" / "t1.h5", log);
  RatingSessionOptions options;
  options.cohort_dir = dir / "cohort";
  options.rater_id = "xvfb-rater";
  options.blind = true;
  options.ratings_csv = dir / "ratings.csv";
  RatingSession session(options);
  // xdotool types into the window once it is mapped: play, seek, then rate 4.
  const pid_t keys = spawn({"/bin/sh", "-c",
                            "for i in $(seq 50); do w=$(xdotool search --name 'eti rate' | head -n1); "
                            "[ -n \"$w\" ] && break; sleep 0.2; done; sleep 0.5; "
                            "xdotool mousemove --window $w 20 20; "
                            "xdotool key --window $w space; sleep 0.5; xdotool key --window $w bracketright; "
                            "sleep 0.5; xdotool key --window $w 4"});
  auto context = create_offscreen_context(GlBackend::automatic);
  std::vector<std::vector<std::string>> shown;
  {
    auto window = make_window_front_end("eti rate", 30.0, &shown);
    const RatingRunResult result = run_rating_session(session, *window, *context, 320, 240);
    EXPECT_TRUE(result.completed) << "the rating key did not arrive";
  }
  waitpid(keys, nullptr, 0);
  const auto ratings = read_ratings_csv(options.ratings_csv);
  ASSERT_EQ(ratings.size(), 1u);
  EXPECT_EQ(ratings[0].score, 4);
  EXPECT_EQ(ratings[0].trial_id, "T-SECRET");
  bool played = false, seeked = false;
  double last_time = -1;
  for (const auto& texts : shown)
    for (const std::string& text : texts) {
      EXPECT_EQ(text.find("SECRET"), std::string::npos) << text;
      if (text.find("playing") != std::string::npos) played = true;
      if (text.rfind("t = ", 0) == 0) {
        const double t = std::stod(text.substr(4));
        if (last_time >= 0 && t - last_time > 0.9) seeked = true;
        last_time = t;
      }
    }
  EXPECT_TRUE(played);
  EXPECT_TRUE(seeked);

  // eti view's loop in the same X server:
  // xdotool seeks +1 s twice, switches the layout and rates 2 on a 1-3 scale, then quits; the rating is in the CSV
  // and the viewer closed past the 2 s seek.
  {
    test::TempDir dir;
    test::MinimalLogOptions log;
    log.frame_count = 300;
    test::write_minimal_trial_log(dir / "t.h5", log);
    const LoggedTrial trial = read_logged_trial(dir / "t.h5");
    const pid_t keys = spawn({"/bin/sh", "-c",
                              "for i in $(seq 50); do w=$(xdotool search --name 'eti view' | head -n1); "
                              "[ -n \"$w\" ] && break; sleep 0.2; done; sleep 0.5; "
                              "xdotool mousemove --window $w 20 20; "
                              "xdotool key --window $w bracketright; sleep 0.3; xdotool key --window $w bracketright; "
                              "sleep 0.3; xdotool key --window $w v; sleep 0.3; xdotool key --window $w 2; "
                              "sleep 0.3; xdotool key --window $w q"});
    auto context = create_offscreen_context(GlBackend::automatic);
    ViewRunResult result;
    {
      ReplayViewer viewer(*context, trial, 320, 240, {"t"});
      auto window = make_window_front_end("eti view", 30.0);
      result = run_viewer(viewer, *window, ViewRating{dir / "ratings.csv", "xvfb", trial.trial_id, 3});
    }
    waitpid(keys, nullptr, 0);
    const auto ratings = read_ratings_csv(dir / "ratings.csv");
    ASSERT_EQ(ratings.size(), 1u) << "the rating key did not arrive";
    EXPECT_EQ(ratings[0].score, 2);
    EXPECT_EQ(ratings[0].scale, 3);
    EXPECT_EQ(result.layout, ViewKind::free);
    EXPECT_GE(result.frame, trial.frame_at(trial.time_s.front() + 2.0));
  }
}

bool any_text(const std::vector<std::vector<std::string>>& shown, const std::string& text) {
  for (const auto& texts : shown)
    if (std::find(texts.begin(), texts.end(), text) != texts.end()) return true;
  return false;
}

// xdotool through XTEST (as a keyboard) into a 640x524 viewer, faster than its frames render (1 ms a seek, 5 ms a
// character): seven seeks, a 14-character comment with capitals and a comma, a rating, End and Home, a click at
// the middle of the timeline. (HighGUI's waitKey alone keeps one key of each frame's burst and, under Qt, types
// every letter lowercase.)
TEST(RatingWindow, FastTypingAndClicksUnderXvfbLoseNothing) {
  const Xvfb& xvfb = shared_xvfb();
  if (!xvfb.ready()) GTEST_SKIP() << "Xvfb or xdotool is not available here";
  setenv("DISPLAY", xvfb.display().c_str(), 1);
  setenv("QT_QPA_PLATFORM", "xcb", 1);
  test::TempDir dir;
  test::MinimalLogOptions log;
  log.frame_count = 600;  // 10 s
  test::write_minimal_trial_log(dir / "t.h5", log);
  const LoggedTrial trial = read_logged_trial(dir / "t.h5");
  const int width = 640, height = 524;  // the view 640x480 over the 44-px timeline
  const pid_t keys = spawn(
      {"/bin/sh", "-c",
       fmt::format("for i in $(seq 50); do w=$(xdotool search --onlyvisible --name 'eti view' | head -n1); "
                   "[ -n \"$w\" ] && break; sleep 0.2; done; sleep 0.5; xdotool mousemove --window $w 20 20; "
                   "xdotool key --delay 1 bracketright bracketright bracketright bracketright bracketright "
                   "bracketright bracketright; sleep 0.6; xdotool key c; xdotool type --delay 5 'Fast typed, ok'; "
                   "xdotool key --delay 20 Return 2 End; sleep 0.6; xdotool key Home; sleep 0.6; "
                   "xdotool mousemove --window $w {} {} click 1; sleep 0.6; xdotool key q",
                   (width - 1) / 2, 480 + 7)});
  auto context = create_offscreen_context(GlBackend::automatic);
  std::vector<std::vector<std::string>> shown;
  ViewRunResult result;
  {
    ReplayViewer viewer(*context, trial, width, height, {"t"});
    auto window = make_window_front_end("eti view", 40.0, &shown);
    result = run_viewer(viewer, *window, ViewRating{dir / "ratings.csv", "xvfb", trial.trial_id, 3});
  }
  waitpid(keys, nullptr, 0);
  EXPECT_TRUE(any_text(shown, "t = 7.00 s")) << "not every seek of the burst arrived";
  const auto ratings = read_ratings_csv(dir / "ratings.csv");
  ASSERT_EQ(ratings.size(), 1u) << "the rating key did not arrive";
  EXPECT_EQ(ratings[0].score, 2);
  EXPECT_EQ(ratings[0].comment, "Fast typed, ok");
  EXPECT_TRUE(any_text(shown, fmt::format("t = {:.2f} s", trial.time_s.back() - trial.time_s.front())))
      << "End did not jump to the last frame";
  EXPECT_TRUE(any_text(shown, "t = 0.00 s"));
  // The click at pixel 319 of 0..639.
  EXPECT_NEAR(result.time_s, trial.time_s.front() + 319.0 / 639.0 * (trial.time_s.back() - trial.time_s.front()), 1e-9);
}

// The live recording window (eti record --input interactive): the first Tab counts (Qt's focus chain does not take
// it), and keys typed while the loop is busy all arrive, in order.
TEST(LiveWindow, EveryTabAndKeyArrivesUnderXvfb) {
  const Xvfb& xvfb = shared_xvfb();
  if (!xvfb.ready()) GTEST_SKIP() << "Xvfb or xdotool is not available here";
  setenv("DISPLAY", xvfb.display().c_str(), 1);
  setenv("QT_QPA_PLATFORM", "xcb", 1);
  const pid_t keys = spawn({"/bin/sh", "-c",
                            "for i in $(seq 50); do w=$(xdotool search --onlyvisible --name 'eti record' | head -n1); "
                            "[ -n \"$w\" ] && break; sleep 0.2; done; sleep 0.5; "
                            "xdotool mousemove --window $w 20 20; xdotool key Tab; sleep 0.3; "
                            "xdotool key --delay 15 w a Tab s d; sleep 0.3; xdotool key Return"});
  std::vector<int> got;
  {
    auto window = make_live_window("eti record", 20.0);
    ShownFrame frame;
    frame.image.width = 320;
    frame.image.height = 220;
    frame.image.rgba.assign(320 * 220 * 4, 60);
    while (std::find(got.begin(), got.end(), 13) == got.end() && std::find(got.begin(), got.end(), 27) == got.end()) {
      window->show(frame);
      for (int key : window->pressed_keys(1)) got.push_back(key);
      std::this_thread::sleep_for(std::chrono::milliseconds(80));  // a busy frame
    }
  }
  waitpid(keys, nullptr, 0);
  EXPECT_EQ(got, (std::vector<int>{9, 'w', 'a', 9, 's', 'd', 13}));
}
// The live window resized (xdotool windowsize) to a wide and to a tall size: the image shown, the split panes and
// the panel together, is scaled into the window whole, its proportions kept (HighGUI's image rectangle), so no
// overlay or panel line is cut off at any window size.
TEST(LiveWindow, ResizedTheWholeImageIsShownWithItsProportions) {
  const Xvfb& xvfb = shared_xvfb();
  if (!xvfb.ready()) GTEST_SKIP() << "Xvfb or xdotool is not available here";
  setenv("DISPLAY", xvfb.display().c_str(), 1);
  setenv("QT_QPA_PLATFORM", "xcb", 1);
  auto window = make_live_window("eti record", 20.0);
  ShownFrame frame;
  frame.image.width = 650;
  frame.image.height = 220;
  frame.image.rgba.assign(650 * 220 * 4, 90);
  auto pump = [&](int ms) {
    for (int i = 0; i < ms / 20; ++i) {
      window->show(frame);
      window->pressed_keys(20);
    }
  };
  pump(600);
  const cv::Rect first = cv::getWindowImageRect("eti record");
  EXPECT_NEAR(first.width, 650, 2);
  EXPECT_NEAR(first.height, 220, 2);
  for (const auto& [width_px, height_px] : {std::pair{1000, 700}, std::pair{400, 500}}) {
    test::run_command(fmt::format("DISPLAY={} xdotool search --name 'eti record' windowsize {} {}", xvfb.display(),
                                  width_px, height_px));
    pump(800);
    const cv::Rect shown = cv::getWindowImageRect("eti record");
    SCOPED_TRACE(fmt::format("window {}x{}: image {}x{}", width_px, height_px, shown.width, shown.height));
    EXPECT_LE(shown.width, width_px);
    EXPECT_LE(shown.height, height_px);
    EXPECT_GE(std::max(shown.width, shown.height), std::min(width_px, height_px) / 2);  // scaled, not left small
    EXPECT_NEAR(static_cast<double>(shown.width) / shown.height, 650.0 / 220.0, 0.04);
  }
}
}  // namespace
}  // namespace eti::render
