#include "eti/replay/renderer.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"

namespace eti::render {
namespace {
constexpr const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 model_view_projection;
uniform mat4 model_view;
uniform mat3 normal_matrix;
uniform vec4 clip_plane;  // view space; used only while GL_CLIP_DISTANCE0 is enabled
out vec3 view_position;
out vec3 view_normal;
void main() {
  view_position = (model_view * vec4(position, 1.0)).xyz;
  view_normal = normal_matrix * normal;
  gl_ClipDistance[0] = dot(clip_plane, vec4(view_position, 1.0));
  gl_Position = model_view_projection * vec4(position, 1.0);
}
)";

// Blinn-Phong with the light at the eye; two-sided so that cut-open anatomy shows its inside. The spot light
// (video laryngoscope) adds a cone and distance fall-off; unlit draws (caps) show the flat colour.
constexpr const char* kFragmentShader = R"(#version 330 core
in vec3 view_position;
in vec3 view_normal;
uniform vec3 diffuse;
uniform float specular;
uniform float shininess;
uniform int unlit;
uniform int spot;
uniform vec2 spot_cosines;  // cos(outer), cos(inner)
uniform float light_range;
uniform float ambient;
out vec4 color;
void main() {
  if (unlit != 0) {
    color = vec4(pow(clamp(diffuse, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
    return;
  }
  vec3 n = normalize(view_normal);
  vec3 to_eye = normalize(-view_position);
  if (dot(n, to_eye) < 0.0) n = -n;
  float lambert = max(dot(n, to_eye), 0.0);
  float highlight = pow(max(dot(n, to_eye), 0.0), shininess);
  float intensity = 1.0;
  if (spot != 0) {
    float distance_ratio = length(view_position) / light_range;
    intensity = smoothstep(spot_cosines.x, spot_cosines.y, to_eye.z) / (1.0 + distance_ratio * distance_ratio);
  }
  vec3 lit = diffuse * (ambient + (1.0 - ambient) * lambert * intensity) + vec3(specular * highlight * intensity);
  color = vec4(pow(clamp(lit, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
}
)";

GLuint compile(const GlFunctions& gl, GLenum type, const char* source) {
  const GLuint shader = gl.CreateShader(type);
  gl.ShaderSource(shader, 1, &source, nullptr);
  gl.CompileShader(shader);
  GLint ok = 0;
  gl.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok == 0) {
    char log[2048] = {};
    gl.GetShaderInfoLog(shader, sizeof log, nullptr, log);
    gl.DeleteShader(shader);
    throw Error(fmt::format("renderer: shader does not compile: {}", log));
  }
  return shader;
}

// About this many triangles per chunk: enough to keep draw calls few, small enough to cull a head-sized mesh well.
constexpr size_t kTrianglesPerChunk = 512;
// Triangles handed to the rasteriser threads at a time (see draw_runs).
constexpr size_t kTrianglesPerFlush = 20000;

// Sorts triangles into the cells of a grid over the mesh's bounding box (by centroid) and returns them in cell
// order with the first triangle of every non-empty cell.
std::vector<Eigen::Vector3i> sort_into_cells(const geometry::MeshData& mesh, std::vector<size_t>& cell_starts) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : mesh.vertices) box.extend(v);
  const size_t wanted_cells = std::max<size_t>(1, mesh.triangles.size() / kTrianglesPerChunk);
  const int per_axis = std::max(1, static_cast<int>(std::ceil(std::cbrt(static_cast<double>(wanted_cells)))));
  const Eigen::Vector3d extent = box.sizes().cwiseMax(1e-12);
  std::vector<std::pair<int, size_t>> keyed(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const Eigen::Vector3d centroid =
        (mesh.vertices.at(tri[0]) + mesh.vertices.at(tri[1]) + mesh.vertices.at(tri[2])) / 3;
    const Eigen::Vector3d unit = (centroid - box.min()).cwiseQuotient(extent);
    int cell = 0;
    for (int axis = 0; axis < 3; ++axis)
      cell = cell * per_axis + std::clamp(static_cast<int>(unit[axis] * per_axis), 0, per_axis - 1);
    keyed[t] = {cell, t};
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::Vector3i> sorted;
  sorted.reserve(keyed.size());
  cell_starts.clear();
  for (size_t i = 0; i < keyed.size(); ++i) {
    if (i == 0 || keyed[i].first != keyed[i - 1].first) cell_starts.push_back(i);
    sorted.push_back(mesh.triangles[keyed[i].second]);
  }
  return sorted;
}

// True when the box lies wholly outside one of the six clip-space half spaces (-w <= x, y, z <= w). The tests are
// linear in homogeneous coordinates, so all eight corners outside one of them means the whole box is.
bool box_outside_frustum(const Eigen::Matrix4f& model_view_projection, const Eigen::Vector3f& lower,
                         const Eigen::Vector3f& upper) {
  int outside[6] = {0, 0, 0, 0, 0, 0};
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector4f p((corner & 1) ? upper.x() : lower.x(), (corner & 2) ? upper.y() : lower.y(),
                            (corner & 4) ? upper.z() : lower.z(), 1.0f);
    const Eigen::Vector4f clip = model_view_projection * p;
    for (int axis = 0; axis < 3; ++axis) {
      outside[2 * axis] += clip[axis] > clip.w();
      outside[2 * axis + 1] += clip[axis] < -clip.w();
    }
  }
  for (int count : outside)
    if (count == 8) return true;
  return false;
}

std::vector<float> flatten(const std::vector<Eigen::Vector3d>& points) {
  std::vector<float> out;
  out.reserve(3 * points.size());
  for (const Eigen::Vector3d& p : points)
    for (int i = 0; i < 3; ++i) out.push_back(static_cast<float>(p[i]));
  return out;
}
// Whether the clip plane passes through a mesh's visible box: a mesh the plane does not cut has even parity
// everywhere, so no cap.
bool plane_cuts_box(const Eigen::Vector4d& clip_plane, const Eigen::Affine3d& world_from_mesh,
                    const Eigen::AlignedBox3f& box) {
  const Eigen::Vector4f plane = (world_from_mesh.matrix().transpose() * clip_plane).cast<float>();
  const Eigen::Vector3f n = plane.head<3>();
  const Eigen::Vector3f nearest = (n.array() >= 0).select(box.min(), box.max());
  return n.dot(nearest) + plane[3] <= 0;
}

// The unit cap quad's placement on the clip plane: centred on the camera target's foot on the plane, reaching past
// the far plane.
Eigen::Matrix4d cap_quad_to_world(const Eigen::Vector4d& clip_plane, const Camera& camera) {
  const Eigen::Vector3d normal = clip_plane.head<3>();
  const double scale = 1.0 / normal.norm();
  const Eigen::Vector3d n = normal * scale;
  const double offset_m = clip_plane[3] * scale;
  const Eigen::Vector3d centre = camera.target_m - (n.dot(camera.target_m) + offset_m) * n;
  const Eigen::Vector3d u = n.unitOrthogonal();
  const Eigen::Vector3d v = n.cross(u);
  const double half_size_m = 2.0 * camera.far_m;
  Eigen::Matrix4d quad_to_world = Eigen::Matrix4d::Identity();
  quad_to_world.block<3, 1>(0, 0) = u * half_size_m;
  quad_to_world.block<3, 1>(0, 1) = v * half_size_m;
  quad_to_world.block<3, 1>(0, 2) = n;
  quad_to_world.block<3, 1>(0, 3) = centre;
  return quad_to_world;
}

// The pixels (x, y, width, height) of the pane the box can cover on screen; the whole pane when a corner is behind
// the eye.
std::array<GLint, 4> screen_footprint(const Eigen::AlignedBox3f& box, const Eigen::Matrix4f& model_view_projection,
                                      const GLint (&pane)[4]) {
  std::array<GLint, 4> footprint = {pane[0], pane[1], pane[2], pane[3]};
  Eigen::Vector2f lower(1, 1), upper(-1, -1);
  bool in_front = true;
  for (int corner = 0; corner < 8 && in_front; ++corner) {
    const Eigen::Vector3f p = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(corner));
    const Eigen::Vector4f clip = model_view_projection * p.homogeneous();
    in_front = clip.w() > 1e-6f;
    const Eigen::Vector2f ndc = clip.head<2>() / clip.w();
    lower = lower.cwiseMin(ndc);
    upper = upper.cwiseMax(ndc);
  }
  if (!in_front) return footprint;
  lower = lower.cwiseMax(-1.0f);
  upper = upper.cwiseMin(1.0f);
  const GLint x0 = pane[0] + static_cast<GLint>(std::floor((lower.x() + 1) * 0.5f * pane[2])) - 1;
  const GLint y0 = pane[1] + static_cast<GLint>(std::floor((lower.y() + 1) * 0.5f * pane[3])) - 1;
  const GLint x1 = pane[0] + static_cast<GLint>(std::ceil((upper.x() + 1) * 0.5f * pane[2])) + 1;
  const GLint y1 = pane[1] + static_cast<GLint>(std::ceil((upper.y() + 1) * 0.5f * pane[3])) + 1;
  footprint[0] = std::max(x0, pane[0]);
  footprint[1] = std::max(y0, pane[1]);
  footprint[2] = std::max(0, std::min(x1, pane[0] + pane[2]) - footprint[0]);
  footprint[3] = std::max(0, std::min(y1, pane[1] + pane[3]) - footprint[1]);
  return footprint;
}
}  // namespace

Eigen::Matrix4f Camera::view_matrix() const {
  const Eigen::Vector3d forward = (target_m - eye_m).normalized();
  const Eigen::Vector3d right = forward.cross(up).normalized();
  const Eigen::Vector3d true_up = right.cross(forward);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = right.transpose();
  view.block<1, 3>(1, 0) = true_up.transpose();
  view.block<1, 3>(2, 0) = -forward.transpose();
  view(0, 3) = -right.dot(eye_m);
  view(1, 3) = -true_up.dot(eye_m);
  view(2, 3) = forward.dot(eye_m);
  return view.cast<float>();
}

Eigen::Matrix4f Camera::projection_matrix(double aspect) const {
  const double f = 1.0 / std::tan(vertical_fov_deg * M_PI / 360.0);
  Eigen::Matrix4d projection = Eigen::Matrix4d::Zero();
  projection(0, 0) = f / aspect;
  projection(1, 1) = f;
  projection(2, 2) = (far_m + near_m) / (near_m - far_m);
  projection(2, 3) = 2.0 * far_m * near_m / (near_m - far_m);
  projection(3, 2) = -1.0;
  return projection.cast<float>();
}

Renderer::Renderer(const OffscreenContext& context, int width, int height)
    : gl_(context.gl()), width_(width), height_(height) {
  if (width < 1 || height < 1 || width > 8192 || height > 8192)
    throw Error(fmt::format("renderer: image size {}x{} is outside 1..8192", width, height));
  gl_.GenFramebuffers(1, &framebuffer_);
  gl_.BindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  gl_.GenRenderbuffers(1, &color_buffer_);
  gl_.BindRenderbuffer(GL_RENDERBUFFER, color_buffer_);
  gl_.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  gl_.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_buffer_);
  gl_.GenRenderbuffers(1, &depth_stencil_buffer_);
  gl_.BindRenderbuffer(GL_RENDERBUFFER, depth_stencil_buffer_);
  gl_.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, width, height);
  gl_.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, depth_stencil_buffer_);
  if (gl_.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw Error("renderer: offscreen framebuffer is incomplete");

  const GLuint vertex = compile(gl_, GL_VERTEX_SHADER, kVertexShader);
  const GLuint fragment = compile(gl_, GL_FRAGMENT_SHADER, kFragmentShader);
  program_ = gl_.CreateProgram();
  gl_.AttachShader(program_, vertex);
  gl_.AttachShader(program_, fragment);
  gl_.LinkProgram(program_);
  gl_.DeleteShader(vertex);
  gl_.DeleteShader(fragment);
  GLint linked = 0;
  gl_.GetProgramiv(program_, GL_LINK_STATUS, &linked);
  if (linked == 0) throw Error("renderer: shader program does not link");
  uniform_model_view_projection_ = gl_.GetUniformLocation(program_, "model_view_projection");
  uniform_model_view_ = gl_.GetUniformLocation(program_, "model_view");
  uniform_normal_matrix_ = gl_.GetUniformLocation(program_, "normal_matrix");
  uniform_diffuse_ = gl_.GetUniformLocation(program_, "diffuse");
  uniform_specular_ = gl_.GetUniformLocation(program_, "specular");
  uniform_shininess_ = gl_.GetUniformLocation(program_, "shininess");
  uniform_clip_plane_ = gl_.GetUniformLocation(program_, "clip_plane");
  uniform_unlit_ = gl_.GetUniformLocation(program_, "unlit");
  uniform_spot_ = gl_.GetUniformLocation(program_, "spot");
  uniform_spot_cosines_ = gl_.GetUniformLocation(program_, "spot_cosines");
  uniform_light_range_ = gl_.GetUniformLocation(program_, "light_range");
  uniform_ambient_ = gl_.GetUniformLocation(program_, "ambient");
  check_gl("setup");
  // The cap: a unit square on z = 0, placed on the clip plane for every cap.
  geometry::MeshData quad;
  quad.vertices = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  quad.triangles = {{0, 1, 2}, {0, 2, 3}};
  cap_quad_ = upload(quad);
}

Renderer::~Renderer() {
  for (GpuMesh& mesh : meshes_) {
    gl_.DeleteBuffers(1, &mesh.position_buffer);
    gl_.DeleteBuffers(1, &mesh.normal_buffer);
    gl_.DeleteBuffers(1, &mesh.index_buffer);
    gl_.DeleteVertexArrays(1, &mesh.vertex_array);
  }
  gl_.DeleteProgram(program_);
  gl_.DeleteRenderbuffers(1, &color_buffer_);
  gl_.DeleteRenderbuffers(1, &depth_stencil_buffer_);
  gl_.DeleteFramebuffers(1, &framebuffer_);
}

void Renderer::check_gl(const char* what) const {
  const GLenum error = gl_.GetError();
  if (error != GL_NO_ERROR) throw Error(fmt::format("renderer: OpenGL error 0x{:x} in {}", error, what));
}

MeshHandle Renderer::upload(const geometry::MeshData& mesh) {
  if (mesh.vertices.empty() || mesh.triangles.empty()) throw Error("renderer: cannot upload an empty mesh");
  GpuMesh gpu;
  std::vector<size_t> cell_starts;
  gpu.triangles = sort_into_cells(mesh, cell_starts);
  for (size_t c = 0; c < cell_starts.size(); ++c) {
    const size_t end = c + 1 < cell_starts.size() ? cell_starts[c + 1] : gpu.triangles.size();
    Chunk chunk;
    chunk.first_index = static_cast<GLsizei>(3 * cell_starts[c]);
    chunk.index_count = static_cast<GLsizei>(3 * (end - cell_starts[c]));
    gpu.chunks.push_back(chunk);
  }
  gl_.GenVertexArrays(1, &gpu.vertex_array);
  gl_.BindVertexArray(gpu.vertex_array);
  gl_.GenBuffers(1, &gpu.position_buffer);
  gl_.GenBuffers(1, &gpu.normal_buffer);
  gl_.GenBuffers(1, &gpu.index_buffer);
  std::vector<std::uint32_t> indices;
  indices.reserve(3 * mesh.triangles.size());
  for (const Eigen::Vector3i& t : gpu.triangles)
    for (int i = 0; i < 3; ++i) indices.push_back(static_cast<std::uint32_t>(t[i]));
  gl_.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, gpu.index_buffer);
  gl_.BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(std::uint32_t)),
                 indices.data(), GL_STATIC_DRAW);
  gpu.index_count = static_cast<GLsizei>(indices.size());
  meshes_.push_back(std::move(gpu));
  const MeshHandle handle{meshes_.size() - 1};
  update(handle, mesh.vertices);
  gl_.BindBuffer(GL_ARRAY_BUFFER, meshes_[handle.index].position_buffer);
  gl_.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  gl_.EnableVertexAttribArray(0);
  gl_.BindBuffer(GL_ARRAY_BUFFER, meshes_[handle.index].normal_buffer);
  gl_.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  gl_.EnableVertexAttribArray(1);
  gl_.BindVertexArray(0);
  check_gl("upload");
  return handle;
}

void Renderer::update(MeshHandle handle, const std::vector<Eigen::Vector3d>& vertices_m) {
  GpuMesh& gpu = meshes_.at(handle.index);
  for (Chunk& chunk : gpu.chunks) {
    Eigen::AlignedBox3f box;
    for (GLsizei t = chunk.first_index / 3; t < (chunk.first_index + chunk.index_count) / 3; ++t)
      for (int i = 0; i < 3; ++i) box.extend(vertices_m.at(gpu.triangles[t][i]).cast<float>());
    chunk.lower = box.min();
    chunk.upper = box.max();
  }
  geometry::MeshData data;
  data.vertices = vertices_m;
  data.triangles = gpu.triangles;
  const std::vector<float> positions = flatten(vertices_m);
  const std::vector<float> normals = flatten(geometry::vertex_normals(data));
  gl_.BindBuffer(GL_ARRAY_BUFFER, gpu.position_buffer);
  gl_.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(positions.size() * sizeof(float)), positions.data(),
                 GL_DYNAMIC_DRAW);
  gl_.BindBuffer(GL_ARRAY_BUFFER, gpu.normal_buffer);
  gl_.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(normals.size() * sizeof(float)), normals.data(),
                 GL_DYNAMIC_DRAW);
}

void Renderer::begin_frame(const Camera& camera, const Eigen::Vector3f& background_rgb, const Viewport& viewport,
                           const Lighting& lighting) {
  Viewport area = viewport;
  if (area.width == 0) area = Viewport{0, 0, width_, height_};
  if (area.width < 1 || area.height < 1 || area.x < 0 || area.y < 0 || area.x + area.width > width_ ||
      area.y + area.height > height_)
    throw Error(fmt::format("renderer: viewport {}x{}+{}+{} is outside the {}x{} image", area.width, area.height,
                            area.x, area.y, width_, height_));
  const GLint gl_y = height_ - area.y - area.height;  // GL rows grow upward
  gl_.BindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  gl_.Viewport(area.x, gl_y, area.width, area.height);
  gl_.Enable(GL_SCISSOR_TEST);
  gl_.Scissor(area.x, gl_y, area.width, area.height);
  pane_[0] = area.x;
  pane_[1] = gl_y;
  pane_[2] = area.width;
  pane_[3] = area.height;
  gl_.ClearColor(background_rgb.x(), background_rgb.y(), background_rgb.z(), 1.0f);
  gl_.ClearStencil(0);
  gl_.StencilMask(0xff);
  gl_.DepthMask(GL_TRUE);
  gl_.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
  gl_.Enable(GL_DEPTH_TEST);
  gl_.DepthFunc(GL_LESS);
  camera_ = camera;
  view_ = camera.view_matrix();
  projection_ = camera.projection_matrix(static_cast<double>(area.width) / area.height);
  set_clip_plane(std::nullopt);
  gl_.UseProgram(program_);
  gl_.Uniform1i(uniform_spot_, lighting.spot ? 1 : 0);
  gl_.Uniform2f(uniform_spot_cosines_, static_cast<float>(std::cos(lighting.spot_outer_deg * M_PI / 180.0)),
                static_cast<float>(std::cos(lighting.spot_inner_deg * M_PI / 180.0)));
  gl_.Uniform1f(uniform_light_range_, static_cast<float>(lighting.range_m));
  gl_.Uniform1f(uniform_ambient_, lighting.ambient);
}

void Renderer::set_clip_plane(const std::optional<Eigen::Vector4d>& world_plane) {
  clip_plane_ = world_plane;
  gl_.UseProgram(program_);
  if (!world_plane) {
    // Also a plane that keeps everything: Mesa's llvmpipe was seen to keep clipping with the distance disabled.
    const Eigen::Vector4f keep_all(0, 0, 0, 1);
    gl_.Uniform4fv(uniform_clip_plane_, 1, keep_all.data());
    gl_.Disable(GL_CLIP_DISTANCE0);
    return;
  }
  if (world_plane->head<3>().norm() == 0.0) throw Error("renderer: clip plane normal is zero");
  // A plane maps with the inverse transpose: p_view = V^-T p_world.
  const Eigen::Vector4f view_plane = view_.inverse().transpose() * world_plane->cast<float>();
  gl_.Uniform4fv(uniform_clip_plane_, 1, view_plane.data());
  gl_.Enable(GL_CLIP_DISTANCE0);
}

void Renderer::set_material_uniforms(const Eigen::Matrix4f& model_view, const Material& material, bool unlit) {
  const Eigen::Matrix4f model_view_projection = projection_ * model_view;
  const Eigen::Matrix3f normal_matrix = model_view.block<3, 3>(0, 0).inverse().transpose();
  gl_.UseProgram(program_);
  gl_.UniformMatrix4fv(uniform_model_view_projection_, 1, GL_FALSE, model_view_projection.data());
  gl_.UniformMatrix4fv(uniform_model_view_, 1, GL_FALSE, model_view.data());
  gl_.UniformMatrix3fv(uniform_normal_matrix_, 1, GL_FALSE, normal_matrix.data());
  gl_.Uniform3fv(uniform_diffuse_, 1, material.diffuse_rgb.data());
  gl_.Uniform1f(uniform_specular_, material.specular);
  gl_.Uniform1f(uniform_shininess_, material.shininess);
  gl_.Uniform1i(uniform_unlit_, unlit ? 1 : 0);
}

void Renderer::draw(MeshHandle handle, const Eigen::Affine3d& world_from_mesh, const Material& material) {
  const GpuMesh& gpu = meshes_.at(handle.index);
  const Eigen::Matrix4f model_view = view_ * world_from_mesh.matrix().cast<float>();
  set_material_uniforms(model_view, material, false);
  draw_runs(gpu, visible_runs(gpu, projection_ * model_view, world_from_mesh));
  check_gl("draw");
}

Renderer::VisibleRuns Renderer::visible_runs(const GpuMesh& gpu, const Eigen::Matrix4f& model_view_projection,
                                             const Eigen::Affine3d& world_from_mesh) const {
  // The clip plane in mesh coordinates: p_mesh = M^T p_world.
  std::optional<Eigen::Vector4f> mesh_plane;
  if (clip_plane_) mesh_plane = (world_from_mesh.matrix().transpose() * *clip_plane_).cast<float>();
  auto visible = [&](const Chunk& chunk) {
    if (box_outside_frustum(model_view_projection, chunk.lower, chunk.upper)) return false;
    if (!mesh_plane) return true;
    // Kept where n.x + d >= 0: the box is wholly cut away when its corner furthest along n is below the plane.
    const Eigen::Vector3f n = mesh_plane->head<3>();
    const Eigen::Vector3f furthest = (n.array() >= 0).select(chunk.upper, chunk.lower);
    return n.dot(furthest) + (*mesh_plane)[3] >= 0;
  };
  VisibleRuns visible_chunks;
  for (const Chunk& chunk : gpu.chunks) {
    if (!visible(chunk)) continue;
    visible_chunks.box.extend(chunk.lower);
    visible_chunks.box.extend(chunk.upper);
    auto& runs = visible_chunks.runs;
    if (!runs.empty() && runs.back().first + runs.back().second == chunk.first_index)
      runs.back().second += chunk.index_count;  // consecutive chunks are one draw call
    else
      runs.emplace_back(chunk.first_index, chunk.index_count);
  }
  return visible_chunks;
}

void Renderer::draw_runs(const GpuMesh& gpu, const VisibleRuns& visible) {
  gl_.BindVertexArray(gpu.vertex_array);
  for (const auto& [first, count] : visible.runs) {
    gl_.DrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT,
                     reinterpret_cast<const void*>(static_cast<std::uintptr_t>(first) * sizeof(std::uint32_t)));
    triangles_submitted_ += static_cast<size_t>(count / 3);
    unflushed_triangles_ += static_cast<size_t>(count / 3);
  }
  gl_.BindVertexArray(0);
  // llvmpipe rasterises a scene only once it is flushed, in its own threads: handing over the work in slices lets
  // them rasterise while this thread transforms and bins the next slice, instead of all of it waiting for Finish.
  if (unflushed_triangles_ >= kTrianglesPerFlush) {
    gl_.Flush();
    unflushed_triangles_ = 0;
  }
}

void Renderer::draw_cap(MeshHandle handle, const Eigen::Affine3d& world_from_mesh, const Eigen::Vector3f& cap_rgb) {
  if (!clip_plane_) throw Error("renderer: draw_cap needs a clip plane");
  const GpuMesh& gpu = meshes_.at(handle.index);
  const Eigen::Matrix4f model_view_projection = projection_ * view_ * world_from_mesh.matrix().cast<float>();
  const VisibleRuns visible = visible_runs(gpu, model_view_projection, world_from_mesh);
  if (visible.runs.empty() || !plane_cuts_box(*clip_plane_, world_from_mesh, visible.box)) return;
  // 1. Parity of the clipped mesh's surfaces along each pixel's ray: odd where the plane is inside the solid
  //    (every crossing of the kept surface lies on one side of the plane point, the eye is outside the solid).
  set_material_uniforms(view_ * world_from_mesh.matrix().cast<float>(), Material{}, true);
  gl_.Enable(GL_STENCIL_TEST);
  gl_.ColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
  gl_.DepthMask(GL_FALSE);
  gl_.Disable(GL_DEPTH_TEST);
  gl_.StencilMask(1);
  gl_.StencilFunc(GL_ALWAYS, 0, 1);
  gl_.StencilOp(GL_KEEP, GL_KEEP, GL_INVERT);
  draw_runs(gpu, visible);
  // 2. Fill the plane where the parity is odd, and reset the stencil there (pass or fail) for the next cap.
  gl_.ColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  gl_.DepthMask(GL_TRUE);
  gl_.Enable(GL_DEPTH_TEST);
  gl_.DepthFunc(GL_LEQUAL);  // caps share one quad, so the later cap wins where two coincide
  gl_.StencilFunc(GL_EQUAL, 1, 1);
  gl_.StencilOp(GL_ZERO, GL_ZERO, GL_ZERO);
  gl_.Disable(GL_CLIP_DISTANCE0);
  Material flat;
  flat.diffuse_rgb = cap_rgb;
  set_material_uniforms(view_ * cap_quad_to_world(*clip_plane_, camera_).cast<float>(), flat, true);
  // Odd parity can only be inside the visible chunks' screen bounds: fill the quad there only (small tissues then
  // cost a few pixels instead of the whole pane).
  const std::array<GLint, 4> footprint = screen_footprint(visible.box, model_view_projection, pane_);
  gl_.Scissor(footprint[0], footprint[1], footprint[2], footprint[3]);
  const GpuMesh& quad = meshes_.at(cap_quad_.index);
  gl_.BindVertexArray(quad.vertex_array);
  gl_.DrawElements(GL_TRIANGLES, quad.index_count, GL_UNSIGNED_INT, nullptr);
  gl_.BindVertexArray(0);
  gl_.Scissor(pane_[0], pane_[1], pane_[2], pane_[3]);
  gl_.Disable(GL_STENCIL_TEST);
  gl_.DepthFunc(GL_LESS);
  gl_.Enable(GL_CLIP_DISTANCE0);
  check_gl("draw cap");
}

std::optional<Eigen::Vector2d> project_to_pixel(const Camera& camera, const Viewport& viewport,
                                                const Eigen::Vector3d& point_m) {
  if (viewport.width < 1 || viewport.height < 1) throw Error("project_to_pixel: the viewport needs its size");
  const Eigen::Vector4d clip =
      camera.projection_matrix(static_cast<double>(viewport.width) / viewport.height).cast<double>() *
      camera.view_matrix().cast<double>() * point_m.homogeneous();
  if (clip.w() <= 1e-12) return std::nullopt;
  const Eigen::Vector2d ndc = clip.head<2>() / clip.w();
  return Eigen::Vector2d(viewport.x + (ndc.x() + 1.0) * 0.5 * viewport.width,
                         viewport.y + (1.0 - ndc.y()) * 0.5 * viewport.height);
}

Image Renderer::read_pixels() {
  Image image;
  image.width = width_;
  image.height = height_;
  image.rgba.resize(static_cast<size_t>(width_) * height_ * 4);
  std::vector<std::uint8_t> bottom_up(image.rgba.size());
  gl_.Finish();
  gl_.BindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  gl_.PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl_.ReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up.data());
  check_gl("read pixels");
  const size_t row = static_cast<size_t>(width_) * 4;
  for (int y = 0; y < height_; ++y) std::copy_n(&bottom_up[(height_ - 1 - y) * row], row, &image.rgba[y * row]);
  return image;
}

void write_png(const std::filesystem::path& path, const Image& image) {
  const cv::Mat rgba(image.height, image.width, CV_8UC4, const_cast<std::uint8_t*>(image.rgba.data()));
  cv::Mat bgra;
  cv::cvtColor(rgba, bgra, cv::COLOR_RGBA2BGRA);
  std::vector<std::uint8_t> encoded;
  if (!cv::imencode(".png", bgra, encoded)) throw Error(fmt::format("cannot encode {}", path.string()));
  write_text_atomically(path, std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size()));
}
}  // namespace eti::render
