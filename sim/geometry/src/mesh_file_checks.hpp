#pragma once
// Checks of a mesh file's text before Assimp parses it: Assimp 5.2 (Debian 12) crashes, aborts or loops without end
// on some malformed PLY headers and OBJ statements (fuzz/regressions/mesh_ply/, mesh_obj/). Each problem is an
// eti::Error "ORIGIN: not a readable ply|obj mesh (...)" naming the line, as Assimp's own failures are.
#include <string>
#include <string_view>

namespace eti::geometry {
/// Throws unless the PLY header is "ply", one format line, then elements (each declared once, a count up to the
/// file size) with their uniquely named properties, and comments, every line text, ended by an end_header line.
void check_ply_header(std::string_view bytes, std::string_view origin);

/// Throws unless every line is text and a statement of a surface mesh: v, vn, vt with finite numbers; f, l, p with
/// corners naming vertices (texture coordinates, normals) given before, 1-based or negative; o, g, s, usemtl; a
/// comment. Returns the text with its material library lines (mtllib) blanked: Assimp would open the file they name
/// from disk, and a patient mesh has no materials.
std::string checked_obj_text(std::string_view bytes, std::string_view origin);
}  // namespace eti::geometry
