// Overlays drawn with cairo: the laser dot's colour and name (green on the glottis, red elsewhere) at the projected
// hit point, the gum-force colour ramp at the projected gum point, the trajectory through projected points, the
// timer / % glottic opening / outcome texts, and that switching an overlay off leaves the frame untouched.
#include "eti/replay/overlays.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "eti/common/error.hpp"

namespace eti::render {
namespace {
constexpr int kWidth = 200, kHeight = 150;

Image grey_image() {
  Image image;
  image.width = kWidth;
  image.height = kHeight;
  image.rgba.assign(static_cast<size_t>(kWidth) * kHeight * 4, 60);
  for (size_t i = 3; i < image.rgba.size(); i += 4) image.rgba[i] = 255;
  return image;
}

std::vector<ViewPane> free_pane() {
  OrbitCamera orbit;
  orbit.azimuth_deg = -90;
  orbit.elevation_deg = 0;
  orbit.distance_m = 0.2;
  return {ViewPane{ViewKind::free, Viewport{0, 0, kWidth, kHeight}, orbit.camera()}};
}

Eigen::Vector2i pixel_of(const std::vector<ViewPane>& panes, const Eigen::Vector3d& point) {
  const auto pixel = project_to_pixel(panes[0].camera, panes[0].viewport, point);
  return Eigen::Vector2i(static_cast<int>(pixel->x()), static_cast<int>(pixel->y()));
}

bool near_colour(const Image& image, const Eigen::Vector2i& at, int r, int g, int b, int tolerance = 2) {
  const std::uint8_t* p = image.pixel(at.x(), at.y());
  return std::abs(p[0] - r) <= tolerance && std::abs(p[1] - g) <= tolerance && std::abs(p[2] - b) <= tolerance;
}

bool drew(const std::vector<DrawnText>& texts, const std::string& text) {
  return std::any_of(texts.begin(), texts.end(), [&](const DrawnText& t) { return t.text == text; });
}

TEST(Overlays, LaserDotIsGreenOnTheGlottisAndRedElsewhere) {
  const auto panes = free_pane();
  OverlayFrame frame;
  frame.sightline_hit_m = Eigen::Vector3d(0.01, 0, 0.005);
  frame.sightline_label = "glottis";
  Image image = grey_image();
  auto texts = draw_overlays(image, panes, frame, parse_overlay_toggles("laser"));
  EXPECT_TRUE(near_colour(image, pixel_of(panes, *frame.sightline_hit_m), 0, 255, 0));
  ASSERT_EQ(texts.size(), 1u);
  EXPECT_EQ(texts[0].text, "glottis");
  frame.sightline_label = "epiglottis";
  image = grey_image();
  texts = draw_overlays(image, panes, frame, parse_overlay_toggles("laser"));
  EXPECT_TRUE(near_colour(image, pixel_of(panes, *frame.sightline_hit_m), 255, 0, 0));
  EXPECT_TRUE(drew(texts, "epiglottis"));
}

TEST(Overlays, GumForceColourRampsFromGreenToRed) {
  EXPECT_EQ(gum_force_rgb(0, 10), Eigen::Vector3f(0, 1, 0));
  EXPECT_EQ(gum_force_rgb(10, 10), Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(gum_force_rgb(25, 10), Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(gum_force_rgb(5, 10), Eigen::Vector3f(0.5f, 0.5f, 0));
  const auto panes = free_pane();
  OverlayFrame frame;
  frame.upper_gum_m = Eigen::Vector3d(-0.02, 0, 0.01);
  frame.gum_force_N = 7.5;
  Image image = grey_image();
  const auto texts = draw_overlays(image, panes, frame, parse_overlay_toggles("gum"));
  const int red = static_cast<int>(std::lround(255 * std::pow(0.75, 1 / 2.2)));
  const int green = static_cast<int>(std::lround(255 * std::pow(0.25, 1 / 2.2)));
  EXPECT_TRUE(near_colour(image, pixel_of(panes, *frame.upper_gum_m), red, green, 0));
  EXPECT_TRUE(drew(texts, "gum 7.5 N"));
}

TEST(Overlays, TrajectoryPassesThroughTheProjectedPoints) {
  const auto panes = free_pane();
  OverlayFrame frame;
  frame.trajectory_m = {Eigen::Vector3d(-0.03, 0, 0), Eigen::Vector3d(0.03, 0, 0)};
  Image image = grey_image();
  draw_overlays(image, panes, frame, parse_overlay_toggles("trajectory"));
  const Eigen::Vector2i mid = pixel_of(panes, Eigen::Vector3d(0, 0, 0));
  const std::uint8_t* p = image.pixel(mid.x(), mid.y());
  EXPECT_GT(p[0], 150);  // yellow over grey
  EXPECT_GT(p[1], 130);
  EXPECT_GT(p[0] - p[2], 80);  // not grey: blue stays low
  const Eigen::Vector2i off = pixel_of(panes, Eigen::Vector3d(0, 0, 0.02));
  EXPECT_TRUE(near_colour(image, off, 60, 60, 60, 0));
}

TEST(Overlays, TextsOfTimerOpeningOutcomeAndAxes) {
  const auto panes = free_pane();
  OverlayFrame frame;
  frame.time_s = 1.5;
  frame.glottic_opening_frac = 0.734;
  frame.outcome_message = "ETT in the trachea";
  frame.axes = {OverlayAxis{"oral", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 0.02}};
  frame.captions = {"trial 3 of 12"};
  Image image = grey_image();
  const auto texts = draw_overlays(image, panes, frame, parse_overlay_toggles("all"));
  EXPECT_TRUE(drew(texts, "t = 1.50 s"));
  EXPECT_TRUE(drew(texts, "73% glottic opening"));
  EXPECT_TRUE(drew(texts, "ETT in the trachea"));
  EXPECT_TRUE(drew(texts, "oral axis"));
  EXPECT_TRUE(drew(texts, "trial 3 of 12"));
  EXPECT_NE(image.rgba, grey_image().rgba);
}

TEST(Overlays, SwitchedOffDrawsNothing) {
  const auto panes = free_pane();
  OverlayFrame frame;
  frame.time_s = 2;
  frame.sightline_hit_m = Eigen::Vector3d::Zero();
  frame.gum_force_N = 3;
  frame.upper_gum_m = Eigen::Vector3d::Zero();
  frame.outcome_message = "done";
  Image image = grey_image();
  const auto texts = draw_overlays(image, panes, frame, parse_overlay_toggles("none"));
  EXPECT_TRUE(texts.empty());
  EXPECT_EQ(image.rgba, grey_image().rgba);
  const OverlayToggles some = parse_overlay_toggles("timer,outcome");
  EXPECT_TRUE(some.timer && some.outcome && !some.laser && !some.gum_force);
  EXPECT_THROW(parse_overlay_toggles("timer,lasers"), Error);
}
}  // namespace
}  // namespace eti::render
