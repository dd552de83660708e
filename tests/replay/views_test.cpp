// The views on a constructed scene: the cross-section shows the tongue's cap colour inside the tongue's analytic
// section and the body's around it; the scope view aimed at the glottis shows the glottis colour at the centre and
// darkens with the spot light's cone; the split layout tiles the image; golden images of every view at 96x72 stay
// within the stated tolerance, and OSMesa and EGL agree.
#include "eti/replay/views.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "eti/common/error.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/renderer.hpp"
#include "synthetic_scene.hpp"

namespace eti::render {
namespace {
namespace fs = std::filesystem;
using namespace test_scene;

Image render(GlBackend backend, ViewKind kind, int width, int height, std::vector<ViewPane>* panes = nullptr) {
  auto context = create_offscreen_context(backend);
  Renderer renderer(*context, width, height);
  const Handles handles = upload(renderer);
  const std::vector<ViewPane> drawn = draw_view(renderer, scene(handles), kind, settings());
  if (panes != nullptr) *panes = drawn;
  return renderer.read_pixels();
}

std::uint8_t encoded(float linear) { return static_cast<std::uint8_t>(std::lround(255.0 * std::pow(linear, 1 / 2.2))); }
bool has_colour(const Image& image, const Eigen::Vector2d& pixel, const Eigen::Vector3f& linear) {
  const std::uint8_t* p = image.pixel(static_cast<int>(pixel.x()), static_cast<int>(pixel.y()));
  for (int c = 0; c < 3; ++c)
    if (std::abs(int(p[c]) - int(encoded(linear[c]))) > 1) return false;
  return true;
}

TEST(Views, CrossSectionShowsTheTongueCapInsideItsSection) {
  std::vector<ViewPane> panes;
  const Image image = render(GlBackend::automatic, ViewKind::xsec, 240, 180, &panes);
  ASSERT_EQ(panes.size(), 1u);
  int inside = 0, around = 0, checked = 0;
  for (int k = 0; k < 16; ++k) {  // the tongue's section on y = 0 is an ellipse with semi-axes (a_x, a_z)
    const double angle = 2 * M_PI * k / 16;
    const Eigen::Vector3d direction(kTongueSemiAxes_m.x() * std::cos(angle), 0,
                                    kTongueSemiAxes_m.z() * std::sin(angle));
    const auto in = project_to_pixel(panes[0].camera, panes[0].viewport, kTongueCentre_m + 0.75 * direction);
    const auto out = project_to_pixel(panes[0].camera, panes[0].viewport, kTongueCentre_m + 1.35 * direction);
    ASSERT_TRUE(in && out);
    inside += has_colour(image, *in, kTongueCap) ? 1 : 0;
    around += has_colour(image, *out, kBodyCap) ? 1 : 0;
    ++checked;
  }
  EXPECT_EQ(inside, checked);
  EXPECT_EQ(around, checked);
  const auto centre = project_to_pixel(panes[0].camera, panes[0].viewport, kTongueCentre_m);
  EXPECT_TRUE(has_colour(image, *centre, kTongueCap));
  // Beyond the body's section: background, not a cap.
  const auto outside = project_to_pixel(panes[0].camera, panes[0].viewport, Eigen::Vector3d(0, 0, 0.045));
  EXPECT_FALSE(has_colour(image, *outside, kBodyCap));
}

TEST(Views, ScopeAimedAtTheGlottisShowsItsColourAtTheCentre) {
  const Image image = render(GlBackend::automatic, ViewKind::scope, 160, 120);
  const std::uint8_t* centre = image.pixel(80, 60);
  // Head-on, no specular: every channel is k * diffuse before the 1/2.2 gamma, so channel ratios are fixed.
  ASSERT_GT(centre[0], 60);
  const double expected_ratio = std::pow(kGlottisRgb.y() / kGlottisRgb.x(), 1 / 2.2);
  EXPECT_NEAR(double(centre[1]) / centre[0], expected_ratio, 0.03);
  EXPECT_NEAR(double(centre[2]) / centre[0], std::pow(kGlottisRgb.z() / kGlottisRgb.x(), 1 / 2.2), 0.03);
  // The glottis ball subtends ~8.6 degrees; a corner (~40 degrees off the axis) is at the cone's edge: darker.
  const std::uint8_t* corner = image.pixel(3, 3);
  EXPECT_LT(int(corner[0]) + corner[1] + corner[2], int(centre[0]) + centre[1] + centre[2]);
}

TEST(Views, SplitTilesTheImageLikeFigure51) {
  const auto panes = layout_panes(ViewKind::split, 640, 480);
  ASSERT_EQ(panes.size(), 3u);
  int area = 0;
  for (const auto& [kind, viewport] : panes) area += viewport.width * viewport.height;
  EXPECT_EQ(area, 640 * 480);
  EXPECT_EQ(panes[0].first, ViewKind::free);
  EXPECT_EQ(panes[0].second.width, 426);
  EXPECT_EQ(panes[1].first, ViewKind::xsec);
  EXPECT_EQ(panes[2].first, ViewKind::scope);
  EXPECT_EQ(panes[2].second.y, 240);
  EXPECT_THROW(layout_panes(ViewKind::split, 2, 2), Error);
}

TEST(Views, OrbitAndCameraParsing) {
  OrbitCamera orbit;
  orbit.azimuth_deg = 90;
  orbit.elevation_deg = 0;
  orbit.distance_m = 0.5;
  const Camera camera = orbit.camera();
  EXPECT_NEAR((camera.eye_m - Eigen::Vector3d(0, 0.5, 0)).norm(), 0, 1e-12);
  orbit.elevation_deg = 90;  // straight above: still a valid up vector
  EXPECT_LT(std::abs(orbit.camera().up.dot(Eigen::Vector3d::UnitZ())), 1e-9);
  const OrbitCamera parsed = parse_orbit_camera("10,20,0.3,0.01,0,0");
  EXPECT_EQ(parsed.azimuth_deg, 10);
  EXPECT_EQ(parsed.target_m.x(), 0.01);
  EXPECT_THROW(parse_orbit_camera("10,20"), Error);
  EXPECT_THROW(parse_orbit_camera("10,x,1"), Error);
  EXPECT_THROW(parse_orbit_camera("10,20,-1"), Error);
  EXPECT_THROW(parse_view_kind("top"), Error);
}

// Golden images: tolerance 3 levels per channel on all but 0.5% of the pixels (llvmpipe versions may differ on
// edge pixels). ETI_UPDATE_GOLDEN=1 rewrites the references.
TEST(Views, GoldenImagesOfEveryView) {
  const fs::path golden_dir = fs::path(ETI_SOURCE_DIR) / "tests/replay/golden";
  const bool update = std::getenv("ETI_UPDATE_GOLDEN") != nullptr;
  for (ViewKind kind : {ViewKind::free, ViewKind::xsec, ViewKind::scope, ViewKind::split}) {
    const Image image = render(GlBackend::osmesa, kind, 96, 72);
    const fs::path path = golden_dir / (std::string("view_") + view_kind_name(kind) + ".png");
    if (update) write_png(path, image);
    const cv::Mat golden = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(golden.empty()) << "missing " << path << " (run with ETI_UPDATE_GOLDEN=1)";
    ASSERT_EQ(golden.cols, image.width);
    ASSERT_EQ(golden.rows, image.height);
    size_t off = 0;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        const cv::Vec4b g = golden.at<cv::Vec4b>(y, x);  // BGRA
        const std::uint8_t* p = image.pixel(x, y);
        const int d = std::max({std::abs(p[0] - g[2]), std::abs(p[1] - g[1]), std::abs(p[2] - g[0])});
        off += d > 3 ? 1 : 0;
      }
    EXPECT_LE(off, image.rgba.size() / 4 / 200) << view_kind_name(kind) << ": " << off << " pixels off";
    // An empty picture would match an empty golden: every view shows more than the background.
    size_t distinct = 0;
    for (size_t i = 4; i < image.rgba.size(); i += 4) distinct += image.rgba[i] != image.rgba[0] ? 1 : 0;
    EXPECT_GT(distinct, image.rgba.size() / 4 / 10) << view_kind_name(kind);
  }
}

// Each pane of the split layout is the view drawn alone at the pane's size (no state leaks between panes, e.g. the
// cross-section's clip plane into the scope pane).
TEST(Views, SplitPanesEqualTheViewsDrawnAlone) {
  std::vector<ViewPane> panes;
  const Image split = render(GlBackend::osmesa, ViewKind::split, 192, 144, &panes);
  ASSERT_EQ(panes.size(), 3u);
  for (const ViewPane& pane : panes) {
    const Image alone = render(GlBackend::osmesa, pane.kind, pane.viewport.width, pane.viewport.height);
    size_t different = 0;
    for (int y = 0; y < alone.height; ++y)
      for (int x = 0; x < alone.width; ++x)
        for (int c = 0; c < 3; ++c)
          different += std::abs(alone.pixel(x, y)[c] - split.pixel(pane.viewport.x + x, pane.viewport.y + y)[c]) > 1;
    EXPECT_EQ(different, 0u) << view_kind_name(pane.kind);
  }
}

TEST(Views, OsmesaAndEglAgreeOnTheSplitView) {
  const Image a = render(GlBackend::osmesa, ViewKind::split, 192, 144);
  const Image b = render(GlBackend::egl, ViewKind::split, 192, 144);
  int max_difference = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) max_difference = std::max(max_difference, std::abs(a.rgba[i] - b.rgba[i]));
  EXPECT_LE(max_difference, 1);
}
}  // namespace
}  // namespace eti::render
