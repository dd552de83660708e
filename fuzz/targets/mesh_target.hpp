#pragma once
// The mesh targets' body: a file's bytes read as patient meshes are (geometry::read_mesh: Assimp from memory, the
// checks before and after it, welding), then the watertightness check every patient mesh goes through.
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_check.hpp"
#include "eti/geometry/mesh_io.hpp"
#include "fuzz_support.hpp"

namespace eti::fuzz {
inline int read_mesh_file(const std::uint8_t* data, std::size_t size, geometry::MeshFormat format) {
  try {
    geometry::check_mesh(geometry::read_mesh(as_text(data, size), format, "fuzz-mesh"));
  } catch (const Error&) {
    // a clear error is the right outcome for a bad mesh file
  }
  return 0;
}
}  // namespace eti::fuzz
