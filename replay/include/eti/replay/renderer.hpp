#pragma once
// Draws lit triangle meshes into an offscreen framebuffer and reads the pixels back. The building block of every
// view (free 3D, cross-section, video laryngoscope): a view sets a camera and draws meshes with materials.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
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

/// A rectangle of the image in pixels, top-left origin (image rows grow downward). Width 0: the whole image.
struct Viewport {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};

/// The light rides on the camera: a head light (uniform, like a lamp at the viewer's eye) or a spot light along
/// the view direction with a cone and distance fall-off (the video laryngoscope's LED at the blade tip).
struct Lighting {
  bool spot = false;
  double spot_inner_deg = 25.0;  // full intensity inside this half-angle
  double spot_outer_deg = 40.0;  // dark beyond this half-angle
  double range_m = 0.04;         // intensity halves at this distance: 1 / (1 + (d / range)^2)
  float ambient = 0.25f;         // share of the diffuse colour lit without the light
};

/// Projects a world point to image pixel coordinates (x right, y down) through `camera` into `viewport` (which
/// must have its size set); empty when the point is behind the camera.
std::optional<Eigen::Vector2d> project_to_pixel(const Camera& camera, const Viewport& viewport,
                                                const Eigen::Vector3d& point_m);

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

  /// Clears `viewport` (default: the whole image) to `background_rgb`, sets the camera and the light; ends any
  /// clip plane. Several begin_frame calls with different viewports compose a split layout in one image.
  void begin_frame(const Camera& camera, const Eigen::Vector3f& background_rgb, const Viewport& viewport = {},
                   const Lighting& lighting = {});
  void draw(MeshHandle mesh, const Eigen::Affine3d& world_from_mesh, const Material& material);
  /// Clips everything drawn afterwards to the half space n.x + d >= 0 (world; plane = (n, d), n need not be unit).
  void set_clip_plane(const std::optional<Eigen::Vector4d>& world_plane);
  /// Caps the cut of a closed mesh with a flat (unlit) colour, as vtkClipClosedSurface does: a stencil parity pass
  /// over the clipped mesh marks the pixels where the clip plane lies inside the solid, then the plane is filled
  /// there (depth-tested against what is drawn, so nearer geometry still hides it). Call after draw(); a cap
  /// drawn later wins over an earlier one on the same pixel (draw enclosing tissue first). Needs a clip plane.
  void draw_cap(MeshHandle mesh, const Eigen::Affine3d& world_from_mesh, const Eigen::Vector3f& cap_rgb);
  /// Waits for drawing and returns the pixels.
  Image read_pixels();

  /// Triangles sent to GL since construction (after culling); tests and benchmarks read it.
  size_t triangles_submitted() const { return triangles_submitted_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  // A run of the index buffer whose triangles lie in one cell of a coarse grid over the mesh, with their bounds:
  // a draw skips the runs outside the pane's frustum or behind the clip plane.
  struct Chunk {
    GLsizei first_index = 0;
    GLsizei index_count = 0;
    Eigen::Vector3f lower{0, 0, 0}, upper{0, 0, 0};
  };
  struct GpuMesh {
    GLuint vertex_array = 0;
    GLuint position_buffer = 0;
    GLuint normal_buffer = 0;
    GLuint index_buffer = 0;
    GLsizei index_count = 0;
    std::vector<Eigen::Vector3i> triangles;  // in index-buffer order; for normals and chunk bounds on update()
    std::vector<Chunk> chunks;
  };
  /// Index-buffer runs (first index, count) of the chunks that may be visible through `model_view_projection` and
  /// are not wholly behind the clip plane, with the bounds of those chunks in mesh coordinates.
  struct VisibleRuns {
    std::vector<std::pair<GLsizei, GLsizei>> runs;
    Eigen::AlignedBox3f box;
  };
  VisibleRuns visible_runs(const GpuMesh& gpu, const Eigen::Matrix4f& model_view_projection,
                           const Eigen::Affine3d& world_from_mesh) const;
  void draw_runs(const GpuMesh& gpu, const VisibleRuns& visible);
  void check_gl(const char* what) const;
  void set_material_uniforms(const Eigen::Matrix4f& model_view, const Material& material, bool unlit);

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
  GLint uniform_clip_plane_ = -1;
  GLint uniform_unlit_ = -1;
  GLint uniform_spot_ = -1;
  GLint uniform_spot_cosines_ = -1;
  GLint uniform_light_range_ = -1;
  GLint uniform_ambient_ = -1;
  Eigen::Matrix4f view_ = Eigen::Matrix4f::Identity();
  Eigen::Matrix4f projection_ = Eigen::Matrix4f::Identity();
  Camera camera_;
  GLint pane_[4] = {0, 0, 0, 0};  // the current viewport in GL coordinates (x, y from the bottom, width, height)
  std::optional<Eigen::Vector4d> clip_plane_;
  MeshHandle cap_quad_;
  std::vector<GpuMesh> meshes_;
  size_t triangles_submitted_ = 0;
  size_t unflushed_triangles_ = 0;
};

/// Writes a PNG atomically (OpenCV's encoder).
void write_png(const std::filesystem::path& path, const Image& image);
}  // namespace eti::render
