// OBJ mesh files, as patient meshes are read (targets/mesh_target.hpp).
#include "mesh_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return eti::fuzz::read_mesh_file(data, size, eti::geometry::MeshFormat::obj);
}
