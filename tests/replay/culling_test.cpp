// Chunk culling in the renderer: a camera that sees a corner of a large mesh submits only the chunks near it, and
// what it skips is truly out of sight (the seen part of the plane has no holes); a clip plane that cuts most of a
// mesh away also skips those chunks, and the kept part is still whole.
#include <gtest/gtest.h>

#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/renderer.hpp"

namespace eti::render {
namespace {
// A flat square grid on z = 0, `cells` x `cells` quads over [-half, half]^2.
geometry::MeshData grid_mesh(int cells, double half_m) {
  geometry::MeshData mesh;
  for (int j = 0; j <= cells; ++j)
    for (int i = 0; i <= cells; ++i)
      mesh.vertices.emplace_back(-half_m + 2 * half_m * i / cells, -half_m + 2 * half_m * j / cells, 0.0);
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      const int a = j * (cells + 1) + i, b = a + 1, c = a + cells + 1, d = c + 1;
      mesh.triangles.emplace_back(a, b, d);
      mesh.triangles.emplace_back(a, d, c);
    }
  return mesh;
}

size_t background_pixels(const Image& image) {
  size_t count = 0;
  for (size_t i = 0; i < image.rgba.size(); i += 4)
    count += (image.rgba[i] | image.rgba[i + 1] | image.rgba[i + 2]) == 0 ? 1 : 0;
  return count;
}

// Looking straight down from 2 cm above the corner (0.9, 0.9) m of a 2 m x 2 m plane: the plane fills the image.
Camera corner_camera() {
  Camera camera;
  camera.eye_m = Eigen::Vector3d(0.9, 0.9, 0.02);
  camera.target_m = Eigen::Vector3d(0.9, 0.9, 0.0);
  camera.up = Eigen::Vector3d::UnitY();
  camera.vertical_fov_deg = 60;
  camera.near_m = 0.001;
  camera.far_m = 1.0;
  return camera;
}

TEST(ChunkCulling, ACornerViewSubmitsFewTrianglesAndLeavesNoHoles) {
  for (GlBackend backend : {GlBackend::osmesa, GlBackend::egl}) {
    auto context = create_offscreen_context(backend);
    Renderer renderer(*context, 64, 64);
    const geometry::MeshData grid = grid_mesh(128, 1.0);  // 32,768 triangles
    const MeshHandle handle = renderer.upload(grid);
    renderer.begin_frame(corner_camera(), Eigen::Vector3f::Zero());
    const size_t before = renderer.triangles_submitted();
    renderer.draw(handle, Eigen::Affine3d::Identity(), Material{});
    const size_t submitted = renderer.triangles_submitted() - before;
    const Image image = renderer.read_pixels();
    EXPECT_EQ(background_pixels(image), 0u) << context->backend_name();
    EXPECT_GT(submitted, 0u);
    EXPECT_LT(submitted, grid.triangles.size() / 10) << context->backend_name();

    // The whole plane in view: everything is submitted.
    Camera far_camera = corner_camera();
    far_camera.eye_m = Eigen::Vector3d(0, 0, 3.0);
    far_camera.target_m = Eigen::Vector3d::Zero();
    far_camera.far_m = 10.0;
    renderer.begin_frame(far_camera, Eigen::Vector3f::Zero());
    const size_t before_far = renderer.triangles_submitted();
    renderer.draw(handle, Eigen::Affine3d::Identity(), Material{});
    EXPECT_EQ(renderer.triangles_submitted() - before_far, grid.triangles.size());

    // A clip plane keeping x >= 0.6 only: chunks wholly at x < 0.6 are skipped, and the kept quarter shows whole
    // (left image columns = x < 0.6 background, right columns lit).
    renderer.begin_frame(far_camera, Eigen::Vector3f::Zero());
    renderer.set_clip_plane(Eigen::Vector4d(1, 0, 0, -0.6));
    const size_t before_clip = renderer.triangles_submitted();
    renderer.draw(handle, Eigen::Affine3d::Identity(), Material{});
    const size_t clipped = renderer.triangles_submitted() - before_clip;
    EXPECT_LT(clipped, grid.triangles.size() / 3);
    const Image cut = renderer.read_pixels();
    // Through a 60-degree lens at 3 m the image spans +-1.73 m; x = 0.6 m is column 32 + 32 * 0.6 / 1.73 = 43.1,
    // x = 1 m is column 50.5.
    for (int y = 20; y < 44; ++y) {
      EXPECT_EQ(cut.pixel(41, y)[0], 0) << y;
      EXPECT_GT(cut.pixel(46, y)[0], 0) << y;
    }
  }
}
}  // namespace
}  // namespace eti::render
