// The offscreen renderer: both context back-ends, silhouettes against the analytic projection of a sphere,
// the shading formula at the centre pixel, depth occlusion, identical pixels across back-ends and runs, PNG I/O.
#include "eti/replay/renderer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "trial_log_fixture.hpp"

namespace eti::render {
namespace {
constexpr int kSize = 256;
const Eigen::Vector3f kBackground(0.0f, 0.0f, 0.0f);

Camera camera_at_distance(double distance_m) {
  Camera camera;
  camera.eye_m = Eigen::Vector3d(0, -distance_m, 0);
  camera.target_m = Eigen::Vector3d::Zero();
  camera.up = Eigen::Vector3d(0, 0, 1);
  camera.vertical_fov_deg = 40.0;
  return camera;
}

Image render_sphere(GlBackend backend, double radius_m, double distance_m, const Material& material) {
  auto context = create_offscreen_context(backend);
  Renderer renderer(*context, kSize, kSize);
  const MeshHandle sphere = renderer.upload(geometry::make_icosphere(radius_m, 5));
  renderer.begin_frame(camera_at_distance(distance_m), kBackground);
  renderer.draw(sphere, Eigen::Affine3d::Identity(), material);
  return renderer.read_pixels();
}

size_t covered_pixels(const Image& image) {
  size_t count = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      count += (p[0] | p[1] | p[2]) != 0 ? 1 : 0;
    }
  return count;
}

TEST(OffscreenContext, BothBackendsGiveCoreProfile33OrNewer) {
  for (GlBackend backend : {GlBackend::osmesa, GlBackend::egl}) {
    auto context = create_offscreen_context(backend);
    const std::string version(reinterpret_cast<const char*>(context->gl().GetString(GL_VERSION)));
    const double number = std::stod(version.substr(0, 3));
    EXPECT_GE(number, 3.3) << context->description();
    EXPECT_NE(version.find("Core Profile"), std::string::npos) << version;
  }
  EXPECT_EQ(parse_gl_backend("egl"), GlBackend::egl);
  EXPECT_THROW(parse_gl_backend("glx"), Error);
}

TEST(Renderer, SphereSilhouetteMatchesAnalyticProjection) {
  const double radius_m = 0.02, distance_m = 0.2;
  const Image image = render_sphere(GlBackend::automatic, radius_m, distance_m, Material{});
  // The tangent cone has half-angle asin(r/d); its image is a disc of radius f tan(asin(r/d)).
  const double focal_px = (kSize / 2.0) / std::tan(20.0 * M_PI / 180.0);
  const double disc_radius_px = focal_px * std::tan(std::asin(radius_m / distance_m));
  const double expected = M_PI * disc_radius_px * disc_radius_px;
  const double measured = static_cast<double>(covered_pixels(image));
  EXPECT_NEAR(measured / expected, 1.0, 0.01) << measured << " px vs " << expected;
}

TEST(Renderer, CentrePixelFollowsTheShadingFormula) {
  Material material;
  material.diffuse_rgb = Eigen::Vector3f(0.6f, 0.3f, 0.2f);
  material.specular = 0.1f;
  const Image image = render_sphere(GlBackend::automatic, 0.02, 0.2, material);
  // Facing the eye: lambert = highlight = 1, so lit = diffuse + specular, then gamma 1/2.2.
  const std::uint8_t* centre = image.pixel(kSize / 2, kSize / 2);
  for (int c = 0; c < 3; ++c) {
    const double lit = std::min(1.0, static_cast<double>(material.diffuse_rgb[c]) + material.specular);
    EXPECT_NEAR(centre[c], 255.0 * std::pow(lit, 1.0 / 2.2), 2.0) << "channel " << c;
  }
  EXPECT_EQ(centre[3], 255);
  const std::uint8_t* corner = image.pixel(2, 2);
  EXPECT_EQ(corner[0] | corner[1] | corner[2], 0);
}

TEST(Renderer, NearerBoxHidesTheSphere) {
  auto context = create_offscreen_context(GlBackend::automatic);
  Renderer renderer(*context, kSize, kSize);
  const MeshHandle sphere = renderer.upload(geometry::make_icosphere(0.02, 3));
  const MeshHandle box = renderer.upload(geometry::make_box_mesh(Eigen::Vector3d(0.01, 0.001, 0.01)));
  Material red, green;
  red.diffuse_rgb = Eigen::Vector3f(1, 0, 0);
  red.specular = 0;
  green.diffuse_rgb = Eigen::Vector3f(0, 1, 0);
  green.specular = 0;
  renderer.begin_frame(camera_at_distance(0.2), kBackground);
  Eigen::Affine3d in_front = Eigen::Affine3d::Identity();
  in_front.translation() = Eigen::Vector3d(0, -0.05, 0);
  renderer.draw(box, in_front, green);  // drawn first, nearer: the sphere behind must not overwrite it
  renderer.draw(sphere, Eigen::Affine3d::Identity(), red);
  const Image image = renderer.read_pixels();
  const std::uint8_t* centre = image.pixel(kSize / 2, kSize / 2);
  EXPECT_EQ(centre[0], 0);
  EXPECT_GT(centre[1], 200);
  const std::uint8_t* side = image.pixel(kSize / 2 + 30, kSize / 2);  // outside the box, on the sphere
  EXPECT_GT(side[0], 100);
  EXPECT_EQ(side[1], 0);
}

TEST(Renderer, SamePixelsOnBothBackendsAndEveryRun) {
  const Material material;
  const Image osmesa = render_sphere(GlBackend::osmesa, 0.02, 0.15, material);
  const Image egl = render_sphere(GlBackend::egl, 0.02, 0.15, material);
  const Image again = render_sphere(GlBackend::egl, 0.02, 0.15, material);
  ASSERT_EQ(osmesa.rgba.size(), egl.rgba.size());
  int max_difference = 0;
  for (size_t i = 0; i < osmesa.rgba.size(); ++i)
    max_difference = std::max(max_difference, std::abs(int(osmesa.rgba[i]) - int(egl.rgba[i])));
  EXPECT_LE(max_difference, 1);
  EXPECT_EQ(egl.rgba, again.rgba);
}

TEST(Renderer, PngRoundTrip) {
  const Image image = render_sphere(GlBackend::automatic, 0.02, 0.2, Material{});
  test::TempDir dir;
  write_png(dir / "sphere.png", image);
  const cv::Mat read = cv::imread((dir / "sphere.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(read.rows, kSize);
  ASSERT_EQ(read.cols, kSize);
  ASSERT_EQ(read.channels(), 4);
  const cv::Vec4b centre = read.at<cv::Vec4b>(kSize / 2, kSize / 2);  // BGRA
  const std::uint8_t* expected = image.pixel(kSize / 2, kSize / 2);
  EXPECT_EQ(centre[2], expected[0]);
  EXPECT_EQ(centre[1], expected[1]);
  EXPECT_EQ(centre[0], expected[2]);
}

TEST(Renderer, BadSizeIsAnError) {
  auto context = create_offscreen_context(GlBackend::automatic);
  EXPECT_THROW(Renderer(*context, 0, 10), Error);
  EXPECT_THROW(Renderer(*context, 100000, 10), Error);
}
}  // namespace
}  // namespace eti::render
