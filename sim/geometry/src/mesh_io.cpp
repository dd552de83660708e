// Surface mesh files through Assimp (reading) and small writers for the three formats (export, tests).
#include "eti/geometry/mesh_io.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <bit>
#include <cctype>
#include <cstdint>
#include <map>
#include <vector>

#include "eti/common/error.hpp"
#include "mesh_file_checks.hpp"

namespace eti::geometry {
std::string_view mesh_format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::obj:
      return "obj";
    case MeshFormat::stl:
      return "stl";
    case MeshFormat::ply:
      return "ply";
  }
  return "obj";
}

std::optional<MeshFormat> mesh_format_from_name(std::string_view name_or_file_name) {
  const std::size_t dot = name_or_file_name.rfind('.');
  std::string extension(dot == std::string_view::npos ? name_or_file_name : name_or_file_name.substr(dot + 1));
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const MeshFormat format : {MeshFormat::obj, MeshFormat::stl, MeshFormat::ply})
    if (extension == mesh_format_name(format)) return format;
  return std::nullopt;
}

namespace {
// Assimp's message may quote the file's bytes: anything but printable ASCII becomes '?', so it stays one line.
std::string printable(std::string text) {
  std::replace_if(
      text.begin(), text.end(), [](char c) { return c < 0x20 || c > 0x7e; }, '?');
  return text;
}

// Faces of fewer than three corners (points, lines, or none: Assimp 5.2's PLY loader makes those of a malformed face
// list and flags the mesh as holding polygons, on which its triangulation aborts) are an error; each mesh's
// primitive types are set from its faces.
void check_primitive_types(const aiScene& scene, std::string_view origin) {
  std::size_t other_primitives = 0;
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    aiMesh& part = *scene.mMeshes[m];
    unsigned types = 0;
    for (unsigned f = 0; f < part.mNumFaces; ++f) {
      const unsigned n = part.mFaces[f].mNumIndices;
      if (n < 3) ++other_primitives;
      types |= n > 3 ? aiPrimitiveType_POLYGON : aiPrimitiveType_TRIANGLE;
    }
    part.mPrimitiveTypes = types;
  }
  if (other_primitives > 0)
    throw Error(
        fmt::format("{}: {} point or line primitives; a surface mesh has only faces", origin, other_primitives));
}
}  // namespace

MeshData read_mesh(std::string_view bytes, MeshFormat format, std::string_view origin) {
  if (bytes.empty()) throw Error(fmt::format("{}: the mesh file is empty", origin));
  if (format == MeshFormat::ply) check_ply_header(bytes, origin);
  std::string obj_text;  // an OBJ file without its material library lines
  if (format == MeshFormat::obj) {
    obj_text = checked_obj_text(bytes, origin);
    bytes = obj_text;
  }
  Assimp::Importer importer;
  // The validation runs first and rejects what later steps would read out of bounds (a face index past the
  // vertices, in a PLY or OBJ file).
  const aiScene* scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), aiProcess_ValidateDataStructure,
                                                     std::string(mesh_format_name(format)).c_str());
  if (scene != nullptr) {
    check_primitive_types(*scene, origin);
    // Triangulate polygons, bake node transforms (OBJ groups, PLY elements) into the vertices; no step that drops
    // or repairs faces: a broken mesh must be reported, not mended behind the user's back.
    scene = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_PreTransformVertices);
  }
  if (scene == nullptr)
    throw Error(fmt::format("{}: not a readable {} mesh ({})", origin, mesh_format_name(format),
                            printable(importer.GetErrorString())));
  MeshData mesh;
  // Weld corners at identical coordinates (exact: a file's shared corner is the same number each time it appears).
  std::map<std::array<double, 3>, std::int32_t> index_of;
  std::size_t other_primitives = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh& part = *scene->mMeshes[m];
    std::vector<std::int32_t> welded(part.mNumVertices);
    for (unsigned v = 0; v < part.mNumVertices; ++v) {
      const aiVector3D& x = part.mVertices[v];
      const std::array<double, 3> key{x.x, x.y, x.z};
      const auto [it, added] = index_of.try_emplace(key, static_cast<std::int32_t>(mesh.vertices.size()));
      if (added) mesh.vertices.emplace_back(key[0], key[1], key[2]);
      welded[v] = it->second;
    }
    for (unsigned f = 0; f < part.mNumFaces; ++f) {
      const aiFace& face = part.mFaces[f];
      if (face.mNumIndices != 3) {
        ++other_primitives;
        continue;
      }
      mesh.triangles.emplace_back(welded[face.mIndices[0]], welded[face.mIndices[1]], welded[face.mIndices[2]]);
    }
  }
  if (other_primitives > 0)
    throw Error(
        fmt::format("{}: {} point or line primitives; a surface mesh has only faces", origin, other_primitives));
  if (mesh.triangles.empty()) throw Error(fmt::format("{}: the file holds no triangles", origin));
  for (const Eigen::Vector3d& v : mesh.vertices)
    if (!v.allFinite()) throw Error(fmt::format("{}: a vertex has a non-finite coordinate", origin));
  return mesh;
}

namespace {
void check_indices(const MeshData& mesh) {
  const auto n = static_cast<std::int64_t>(mesh.vertices.size());
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int c = 0; c < 3; ++c)
      if (t[c] < 0 || t[c] >= n) throw Error(fmt::format("write_mesh: vertex index {} outside [0, {})", t[c], n));
}

void append_float(std::string& out, float value) {
  const auto bits = std::bit_cast<std::uint32_t>(value);  // STL is little-endian; so is every machine we build for
  for (int byte = 0; byte < 4; ++byte) out.push_back(static_cast<char>((bits >> (8 * byte)) & 0xffu));
}

std::string write_stl(const MeshData& mesh) {
  std::string out(80, ' ');
  out.replace(0, 21, "eti binary STL mesh  ");
  const auto count = static_cast<std::uint32_t>(mesh.triangles.size());
  for (int byte = 0; byte < 4; ++byte) out.push_back(static_cast<char>((count >> (8 * byte)) & 0xffu));
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(t[1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(t[2])];
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    for (const Eigen::Vector3d* v : {&n, &a, &b, &c})
      for (int k = 0; k < 3; ++k) append_float(out, static_cast<float>((*v)[k]));
    out.append(2, '\0');  // attribute byte count
  }
  return out;
}

std::string write_ply(const MeshData& mesh) {
  std::string out = fmt::format(
      "ply\nformat ascii 1.0\ncomment eti mesh\nelement vertex {}\nproperty double x\nproperty double y\n"
      "property double z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
      mesh.vertices.size(), mesh.triangles.size());
  for (const Eigen::Vector3d& v : mesh.vertices) out += fmt::format("{} {} {}\n", v.x(), v.y(), v.z());
  for (const Eigen::Vector3i& t : mesh.triangles) out += fmt::format("3 {} {} {}\n", t[0], t[1], t[2]);
  return out;
}

std::string write_obj(const MeshData& mesh) {
  std::string out = "# eti mesh\n";
  for (const Eigen::Vector3d& v : mesh.vertices) out += fmt::format("v {} {} {}\n", v.x(), v.y(), v.z());
  for (const Eigen::Vector3i& t : mesh.triangles) out += fmt::format("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
  return out;
}
}  // namespace

std::string write_mesh(const MeshData& mesh, MeshFormat format) {
  check_indices(mesh);
  switch (format) {
    case MeshFormat::stl:
      return write_stl(mesh);
    case MeshFormat::ply:
      return write_ply(mesh);
    case MeshFormat::obj:
      return write_obj(mesh);
  }
  return write_obj(mesh);
}
}  // namespace eti::geometry
