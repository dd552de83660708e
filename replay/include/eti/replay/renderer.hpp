#pragma once
// Draws lit triangle meshes into an offscreen framebuffer and reads the pixels back. The building block of every
// view (free 3D, cross-section, video laryngoscope): a view sets a camera and draws meshes with materials.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "eti/geometry/triangle_mesh.hpp"
#include "eti/replay/offscreen_context.hpp"

namespace eti::render {

/// RGBA8 pixels, top row first.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;
  const std::uint8_t* pixel(int x, int y) const { return &rgba[4 * (static_cast<size_t>(y) * width + x)]; }
};

struct Material {
  Eigen::Vector3f diffuse_rgb{0.8f, 0.5f, 0.5f};  // linear 0..1
  float specular = 0.15f;                         // 0 = matte; glossy tissue uses more
  float shininess = 24.0f;
};

/// A pinhole camera in world space (metres). Right-handed view; +y of the image is `up`.
struct Camera {
  Eigen::Vector3d eye_m{0, -0.2, 0};
  Eigen::Vector3d target_m{0, 0, 0};
  Eigen::Vector3d up{0, 0, 1};
  double vertical_fov_deg = 40.0;
  double near_m = 0.005;
  double far_m = 2.0;
  Eigen::Matrix4f view_matrix() const;
  Eigen::Matrix4f projection_matrix(double aspect) const;
};

/// Index of an uploaded mesh.
struct MeshHandle {
  size_t index = 0;
};

class Renderer {
 public:
  /// Needs a current context; `width` x `height` pixels, 4x the work of 1/2 the size.
  Renderer(const OffscreenContext& context, int width, int height);
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  ~Renderer();

  /// Uploads a mesh (with smooth vertex normals). Deforming meshes call update() with new vertex positions.
  MeshHandle upload(const geometry::MeshData& mesh);
  void update(MeshHandle mesh, const std::vector<Eigen::Vector3d>& vertices_m);

  /// Clears to `background_rgb` and sets the camera and a head light (light at the eye, like a laryngoscope).
  void begin_frame(const Camera& camera, const Eigen::Vector3f& background_rgb);
  void draw(MeshHandle mesh, const Eigen::Affine3d& world_from_mesh, const Material& material);
  /// Waits for drawing and returns the pixels.
  Image read_pixels();

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct GpuMesh {
    GLuint vertex_array = 0;
    GLuint position_buffer = 0;
    GLuint normal_buffer = 0;
    GLuint index_buffer = 0;
    GLsizei index_count = 0;
    std::vector<Eigen::Vector3i> triangles;  // for recomputing normals on update()
  };
  void check_gl(const char* what) const;

  const GlFunctions& gl_;
  int width_;
  int height_;
  GLuint framebuffer_ = 0;
  GLuint color_buffer_ = 0;
  GLuint depth_stencil_buffer_ = 0;
  GLuint program_ = 0;
  GLint uniform_model_view_projection_ = -1;
  GLint uniform_model_view_ = -1;
  GLint uniform_normal_matrix_ = -1;
  GLint uniform_diffuse_ = -1;
  GLint uniform_specular_ = -1;
  GLint uniform_shininess_ = -1;
  Eigen::Matrix4f view_ = Eigen::Matrix4f::Identity();
  Eigen::Matrix4f projection_ = Eigen::Matrix4f::Identity();
  std::vector<GpuMesh> meshes_;
};

/// Writes a PNG atomically (OpenCV's encoder).
void write_png(const std::filesystem::path& path, const Image& image);
}  // namespace eti::render
