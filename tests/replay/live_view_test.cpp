// The live view of `eti record --input interactive` on the real term-coarse scene: a pushed frame is drawn from the
// simulation's State with the seed-5.7 overlays (timer, gum force, % glottic opening, outcome) and the key help
// panel at the right of the view; the view keys switch the layout. ETI_LIVE_VIEW_PNG=path writes the frame.
#include "eti/replay/live_view.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "eti/airway/scene.hpp"
#include "eti/recorder/interactive_input.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/schema/scene.hpp"

namespace eti::render {
namespace {

bool any_text(const std::vector<std::string>& texts, const std::string& part) {
  return std::any_of(texts.begin(), texts.end(),
                     [&](const std::string& text) { return text.find(part) != std::string::npos; });
}

TEST(LiveView, DrawsTheSimulatedStateWithGuidanceOverlaysAndTheKeyPanel) {
  const std::string scene_text = schema::load_scene_text("term-coarse");
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(scene_text, "term-coarse"));
  const recorder::InteractiveStart start =
      recorder::interactive_start(recorder::make_operator_scene(scene, recorder::operator_preset("intermediate")));
  auto context = create_offscreen_context(GlBackend::automatic);
  std::vector<std::string> help;
  for (const auto& line : recorder::interactive_key_help()) help.push_back(line.keys + "  " + line.action);
  const int width = 320, height = 220;
  LiveView view(*context, scene_text, scene.model.settings.frame_dt_s, {"glottis", "tongue"}, width, height, help);
  const sim::State state = sim::initial_state(scene.model);
  LiveFrame frame;
  frame.time_s = 1.5;
  frame.laryngoscope = start.scope;
  frame.ett = start.ett;
  frame.gum_force_N = 12.0;
  frame.glottic_opening_frac = 0.4;
  frame.outcome = "trachea";
  view.push(frame, state);
  EXPECT_EQ(view.frame_count(), 1u);
  const ShownFrame shown = view.compose({"active: laryngoscope"});
  EXPECT_EQ(shown.image.width, width + kLiveHelpPanelWidth);
  EXPECT_EQ(shown.image.height, height);
  EXPECT_TRUE(any_text(shown.texts, "t = 1.50 s"));
  EXPECT_TRUE(any_text(shown.texts, "40% glottic opening"));
  EXPECT_TRUE(any_text(shown.texts, "trachea"));  // the outcome message
  EXPECT_TRUE(any_text(shown.texts, "W / S"));    // the help panel
  EXPECT_TRUE(any_text(shown.texts, "active: laryngoscope"));
  // The seed's guidance in the panel, in words: trial time, attempts, opening, laser dot and gum force colours.
  EXPECT_TRUE(any_text(shown.texts, "trial time 1.5 s"));
  EXPECT_TRUE(any_text(shown.texts, "attempts: blade 0, tube 0"));
  EXPECT_TRUE(any_text(shown.texts, "glottic opening 40 %"));
  EXPECT_TRUE(any_text(shown.texts, "laser dot: red (nothing named)"));
  EXPECT_TRUE(any_text(shown.texts, "gum force 12.0 N (red)"));
  EXPECT_EQ(std::count_if(shown.texts.begin(), shown.texts.end(),
                          [](const std::string& text) { return text.find("trachea") != std::string::npos; }),
            2);  // on the view and in the panel
  // The panel is its flat colour where no text is (bottom right corner); the view is not (it drew the anatomy).
  const std::uint8_t* panel = shown.image.pixel(shown.image.width - 2, height - 2);
  EXPECT_EQ(panel[0], 24);
  EXPECT_EQ(panel[1], 26);
  EXPECT_EQ(panel[2], 32);
  size_t lit = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      if (shown.image.pixel(x, y)[0] > 120) ++lit;
  EXPECT_GT(lit, static_cast<size_t>(width * height / 20)) << "the anatomy was not drawn";
  if (const char* path = std::getenv("ETI_LIVE_VIEW_PNG")) {
    const cv::Mat rgba(shown.image.height, shown.image.width, CV_8UC4,
                       const_cast<std::uint8_t*>(shown.image.rgba.data()));
    cv::Mat bgr;
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    cv::imwrite(path, bgr);
  }
  // View keys: v goes from split to the free view; other keys are not the view's.
  EXPECT_EQ(view.layout(), ViewKind::split);
  EXPECT_TRUE(view.handle_key('v'));
  EXPECT_EQ(view.layout(), ViewKind::free);
  EXPECT_FALSE(view.handle_key('w'));
  frame.time_s = 1.5 + scene.model.settings.frame_dt_s;
  view.push(frame, state);
  EXPECT_TRUE(any_text(view.compose({}).texts, "[free]"));
}
// The hand-over between the simulation and the render thread: the renderer takes only whole frames (a frame's
// State, time and tick always belong together, while the simulation publishes as fast as it can on another
// thread), always the newest, and the events of frames it skipped come with the next frame it takes.
TEST(FrameMailbox, TheRendererTakesWholeNewestFramesAndNoEventIsLost) {
  FrameMailbox mailbox;
  constexpr int kFrames = 3000;
  std::thread simulation([&] {
    sim::State state;
    for (int tick = 0; tick < kFrames; ++tick) {
      state.time_s = tick / 60.0;
      state.frame = static_cast<std::uint64_t>(tick);
      state.positions_m.assign(200, Eigen::Vector3d::Constant(tick));
      LiveFrame frame;
      frame.time_s = state.time_s;
      frame.events.push_back({frame.time_s, 2, static_cast<double>(tick)});
      mailbox.publish(frame, state, tick, tick % 2 == 0);
    }
    mailbox.close();
  });
  PublishedFrame taken;
  std::int64_t last_tick = -1;
  std::vector<double> event_values;
  for (bool open = true; open;) {
    open = !mailbox.closed();
    if (!mailbox.take(taken)) continue;
    ASSERT_GT(taken.tick, last_tick);
    last_tick = taken.tick;
    ASSERT_EQ(taken.state.frame, static_cast<std::uint64_t>(taken.tick));
    ASSERT_EQ(taken.frame.time_s, taken.state.time_s);
    ASSERT_EQ(taken.scope_active, taken.tick % 2 == 0);
    ASSERT_EQ(taken.state.positions_m.size(), 200u);
    for (const Eigen::Vector3d& p : taken.state.positions_m) ASSERT_EQ(p.x(), static_cast<double>(taken.tick));
    for (const LoggedEvent& event : taken.frame.events) event_values.push_back(event.value);
  }
  simulation.join();
  EXPECT_EQ(last_tick, kFrames - 1);  // the last frame is always taken
  ASSERT_EQ(event_values.size(), static_cast<size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) ASSERT_EQ(event_values[i], i);
  EXPECT_EQ(mailbox.published(), kFrames);
  EXPECT_LE(mailbox.taken(), kFrames);
}
}  // namespace
}  // namespace eti::render
