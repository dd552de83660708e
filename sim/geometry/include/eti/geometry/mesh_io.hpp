#pragma once
// Reading and writing surface meshes (OBJ, STL ascii / binary, PLY ascii / binary), e.g. segmentations exported from
// ITK-SNAP or 3D Slicer. Reading goes through Assimp; the reader welds vertices at identical coordinates (STL stores
// each triangle's corners separately), so a closed surface comes back as a closed, indexed mesh. Coordinates are
// returned as they are in the file (no unit conversion: that is the caller's, see airway's patient meshes).
#include <optional>
#include <string>
#include <string_view>

#include "eti/geometry/triangle_mesh.hpp"

namespace eti::geometry {
enum class MeshFormat { obj, stl, ply };

/// "obj", "stl", "ply".
std::string_view mesh_format_name(MeshFormat format);
/// From a name ("obj", "STL", ...) or a file name's extension ("tongue.stl"); nullopt when neither.
std::optional<MeshFormat> mesh_format_from_name(std::string_view name_or_file_name);

/// Parses a file's bytes. Every face must be a triangle or a polygon (triangulated); point and line primitives, an
/// empty file or one Assimp cannot read throw eti::Error naming `origin`. Several meshes in one file (OBJ groups) are
/// merged. Labels are left empty.
MeshData read_mesh(std::string_view bytes, MeshFormat format, std::string_view origin);

/// Writes `mesh` (binary STL, ASCII PLY, OBJ), coordinates as given, full double precision in the text formats and
/// single precision in STL (its only precision). Throws eti::Error for out-of-range indices.
std::string write_mesh(const MeshData& mesh, MeshFormat format);
}  // namespace eti::geometry
