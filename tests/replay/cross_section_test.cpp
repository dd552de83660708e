// Clip plane and stencil capping of closed meshes: a sphere inside a box, cut through both centres. The caps must
// fill the analytic cross-sections (a disc inside a square) with their flat colours, the inner solid's cap must win
// over the enclosing one, and nothing on the clipped side of the plane may be drawn.
#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/renderer.hpp"

namespace eti::render {
namespace {
constexpr int kSize = 200;
constexpr double kEyeDistance_m = 0.3;
constexpr double kSphereRadius_m = 0.02;
constexpr double kBoxHalf_m = 0.04;
const Eigen::Vector3f kSphereCap(0.9f, 0.1f, 0.1f);
const Eigen::Vector3f kBoxCap(0.1f, 0.2f, 0.9f);

std::uint8_t encoded(float linear) { return static_cast<std::uint8_t>(std::lround(255.0 * std::pow(linear, 1 / 2.2))); }

struct CutScene {
  Image image;
  double focal_px = 0;
};

// Eye on the clipped side (x < 0) looking along +x at the plane x = 0, which keeps x >= 0.
CutScene render_cut(GlBackend backend, bool caps) {
  auto context = create_offscreen_context(backend);
  Renderer renderer(*context, kSize, kSize);
  const MeshHandle sphere = renderer.upload(geometry::make_icosphere(kSphereRadius_m, 5));
  const MeshHandle box = renderer.upload(geometry::make_box_mesh(Eigen::Vector3d::Constant(kBoxHalf_m), 4));
  const MeshHandle marker = renderer.upload(geometry::make_icosphere(0.01, 3));
  Camera camera;
  camera.eye_m = Eigen::Vector3d(-kEyeDistance_m, 0, 0);
  camera.target_m = Eigen::Vector3d::Zero();
  camera.up = Eigen::Vector3d::UnitZ();
  camera.vertical_fov_deg = 30;
  renderer.begin_frame(camera, Eigen::Vector3f::Zero());
  renderer.set_clip_plane(Eigen::Vector4d(1, 0, 0, 0));
  Material green;
  green.diffuse_rgb = Eigen::Vector3f(0, 1, 0);
  Eigen::Affine3d clipped_side = Eigen::Affine3d::Identity();
  clipped_side.translation() = Eigen::Vector3d(-0.1, 0.0, 0.05);  // wholly at x < 0, in view above the box
  renderer.draw(marker, clipped_side, green);
  Material tissue;
  renderer.draw(box, Eigen::Affine3d::Identity(), tissue);
  if (caps) renderer.draw_cap(box, Eigen::Affine3d::Identity(), kBoxCap);
  renderer.draw(sphere, Eigen::Affine3d::Identity(), tissue);
  if (caps) renderer.draw_cap(sphere, Eigen::Affine3d::Identity(), kSphereCap);
  CutScene out;
  out.image = renderer.read_pixels();
  out.focal_px = (kSize / 2.0) / std::tan(15.0 * M_PI / 180.0);
  return out;
}

bool has_colour(const std::uint8_t* p, const Eigen::Vector3f& linear) {
  for (int c = 0; c < 3; ++c)
    if (std::abs(int(p[c]) - int(encoded(linear[c]))) > 1) return false;
  return true;
}

TEST(CrossSection, CapsFillTheAnalyticSections) {
  const CutScene cut = render_cut(GlBackend::automatic, true);
  const double disc_px = cut.focal_px * kSphereRadius_m / kEyeDistance_m;
  const double square_px = cut.focal_px * kBoxHalf_m / kEyeDistance_m;
  size_t sphere_inside = 0, sphere_pixels = 0, box_pixels = 0, box_ring = 0, misplaced = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      const double dx = x + 0.5 - kSize / 2.0, dy = y + 0.5 - kSize / 2.0;
      const double r = std::hypot(dx, dy);
      const std::uint8_t* p = cut.image.pixel(x, y);
      const bool sphere_cap = has_colour(p, kSphereCap), box_cap = has_colour(p, kBoxCap);
      if (r < disc_px - 1.5) {  // inside the disc (one-pixel margin for rasterisation of the tessellated edge)
        ++sphere_pixels;
        sphere_inside += sphere_cap ? 1 : 0;
      } else if (r > disc_px + 1.5 && std::max(std::abs(dx), std::abs(dy)) < square_px - 1.5) {
        ++box_ring;
        box_pixels += box_cap ? 1 : 0;
      } else if (std::max(std::abs(dx), std::abs(dy)) > square_px + 1.5) {
        misplaced += (sphere_cap || box_cap) ? 1 : 0;
      }
    }
  EXPECT_GT(sphere_pixels, 1000u);
  EXPECT_EQ(sphere_inside, sphere_pixels) << "sphere cap missing inside its disc";
  EXPECT_GT(box_ring, 3000u);
  EXPECT_EQ(box_pixels, box_ring) << "box cap missing between the disc and the square";
  EXPECT_EQ(misplaced, 0u) << "cap colour outside the box's section";
}

TEST(CrossSection, NothingOnTheClippedSide) {
  const CutScene cut = render_cut(GlBackend::automatic, true);
  size_t green = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      const std::uint8_t* p = cut.image.pixel(x, y);
      green += (p[1] > 100 && p[0] < 50 && p[2] < 50) ? 1 : 0;
    }
  EXPECT_EQ(green, 0u) << "the marker at x < 0 was drawn";
  // Above the box, where the marker would be, the background shows.
  const double marker_row = kSize / 2.0 - cut.focal_px * 0.05 / (kEyeDistance_m - 0.1);
  const std::uint8_t* p = cut.image.pixel(kSize / 2, static_cast<int>(marker_row));
  EXPECT_EQ(p[0] | p[1] | p[2], 0);
}

TEST(CrossSection, WithoutCapsTheInsideShowsShaded) {
  const CutScene open = render_cut(GlBackend::automatic, false);
  const std::uint8_t* centre = open.image.pixel(kSize / 2, kSize / 2);
  EXPECT_FALSE(has_colour(centre, kSphereCap));
  EXPECT_GT(centre[0], 0);  // the sphere's inner (back) face, lit two-sided
}

TEST(CrossSection, SameCapsOnBothBackends) {
  const CutScene a = render_cut(GlBackend::osmesa, true);
  const CutScene b = render_cut(GlBackend::egl, true);
  size_t different = 0;
  for (size_t i = 0; i < a.image.rgba.size(); ++i)
    different += std::abs(int(a.image.rgba[i]) - int(b.image.rgba[i])) > 1;
  EXPECT_EQ(different, 0u);
}

TEST(CrossSection, CapWithoutPlaneIsAnError) {
  auto context = create_offscreen_context(GlBackend::automatic);
  Renderer renderer(*context, 16, 16);
  const MeshHandle sphere = renderer.upload(geometry::make_icosphere(0.01, 1));
  renderer.begin_frame(Camera{}, Eigen::Vector3f::Zero());
  EXPECT_THROW(renderer.draw_cap(sphere, Eigen::Affine3d::Identity(), kSphereCap), Error);
  EXPECT_THROW(renderer.set_clip_plane(Eigen::Vector4d(0, 0, 0, 1)), Error);
  EXPECT_THROW(renderer.begin_frame(Camera{}, Eigen::Vector3f::Zero(), Viewport{10, 10, 10, 10}), Error);
}
}  // namespace
}  // namespace eti::render
