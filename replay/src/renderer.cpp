#include "eti/replay/renderer.hpp"

#include <fmt/format.h>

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
out vec3 view_position;
out vec3 view_normal;
void main() {
  view_position = (model_view * vec4(position, 1.0)).xyz;
  view_normal = normal_matrix * normal;
  gl_Position = model_view_projection * vec4(position, 1.0);
}
)";

// Blinn-Phong with the light at the eye; two-sided so that cut-open anatomy shows its inside.
constexpr const char* kFragmentShader = R"(#version 330 core
in vec3 view_position;
in vec3 view_normal;
uniform vec3 diffuse;
uniform float specular;
uniform float shininess;
out vec4 color;
void main() {
  vec3 n = normalize(view_normal);
  vec3 to_eye = normalize(-view_position);
  if (dot(n, to_eye) < 0.0) n = -n;
  float lambert = max(dot(n, to_eye), 0.0);
  float highlight = pow(max(dot(n, to_eye), 0.0), shininess);
  vec3 lit = diffuse * (0.25 + 0.75 * lambert) + vec3(specular * highlight);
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

std::vector<float> flatten(const std::vector<Eigen::Vector3d>& points) {
  std::vector<float> out;
  out.reserve(3 * points.size());
  for (const Eigen::Vector3d& p : points)
    for (int i = 0; i < 3; ++i) out.push_back(static_cast<float>(p[i]));
  return out;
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
  check_gl("setup");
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
  gpu.triangles = mesh.triangles;
  gl_.GenVertexArrays(1, &gpu.vertex_array);
  gl_.BindVertexArray(gpu.vertex_array);
  gl_.GenBuffers(1, &gpu.position_buffer);
  gl_.GenBuffers(1, &gpu.normal_buffer);
  gl_.GenBuffers(1, &gpu.index_buffer);
  std::vector<std::uint32_t> indices;
  indices.reserve(3 * mesh.triangles.size());
  for (const Eigen::Vector3i& t : mesh.triangles)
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

void Renderer::begin_frame(const Camera& camera, const Eigen::Vector3f& background_rgb) {
  gl_.BindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  gl_.Viewport(0, 0, width_, height_);
  gl_.ClearColor(background_rgb.x(), background_rgb.y(), background_rgb.z(), 1.0f);
  gl_.ClearStencil(0);
  gl_.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
  gl_.Enable(GL_DEPTH_TEST);
  gl_.DepthFunc(GL_LESS);
  view_ = camera.view_matrix();
  projection_ = camera.projection_matrix(static_cast<double>(width_) / height_);
}

void Renderer::draw(MeshHandle handle, const Eigen::Affine3d& world_from_mesh, const Material& material) {
  const GpuMesh& gpu = meshes_.at(handle.index);
  const Eigen::Matrix4f model_view = view_ * world_from_mesh.matrix().cast<float>();
  const Eigen::Matrix4f model_view_projection = projection_ * model_view;
  const Eigen::Matrix3f normal_matrix = model_view.block<3, 3>(0, 0).inverse().transpose();
  gl_.UseProgram(program_);
  gl_.UniformMatrix4fv(uniform_model_view_projection_, 1, GL_FALSE, model_view_projection.data());
  gl_.UniformMatrix4fv(uniform_model_view_, 1, GL_FALSE, model_view.data());
  gl_.UniformMatrix3fv(uniform_normal_matrix_, 1, GL_FALSE, normal_matrix.data());
  gl_.Uniform3fv(uniform_diffuse_, 1, material.diffuse_rgb.data());
  gl_.Uniform1f(uniform_specular_, material.specular);
  gl_.Uniform1f(uniform_shininess_, material.shininess);
  gl_.BindVertexArray(gpu.vertex_array);
  gl_.DrawElements(GL_TRIANGLES, gpu.index_count, GL_UNSIGNED_INT, nullptr);
  gl_.BindVertexArray(0);
  check_gl("draw");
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
