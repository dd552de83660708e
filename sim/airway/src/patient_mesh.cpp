#include "eti/airway/patient_mesh.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_check.hpp"
#include "eti/geometry/mesh_io.hpp"

namespace eti::airway {
PartReplacement read_patient_mesh(const schema::PatientMesh& patient_mesh) {
  const std::string source =
      patient_mesh.file_name.empty() ? "patient mesh of '" + patient_mesh.part + "'" : patient_mesh.file_name;
  const std::optional<Part> part = part_from_label(patient_mesh.part);
  if (!part) throw Error(fmt::format("{}: '{}' is not a part label", source, patient_mesh.part));
  const std::optional<geometry::MeshFormat> format = geometry::mesh_format_from_name(patient_mesh.format);
  if (!format) throw Error(fmt::format("{}: unknown mesh format '{}'", source, patient_mesh.format));
  PartReplacement replacement;
  replacement.part = *part;
  replacement.source = source;
  replacement.mesh = geometry::read_mesh(patient_mesh.bytes, *format, source);
  const auto& m = patient_mesh.registration;
  Eigen::Matrix3d rotation;
  rotation << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
  const Eigen::Vector3d translation(m[3], m[7], m[11]);
  for (Eigen::Vector3d& v : replacement.mesh.vertices) v = patient_mesh.metres_per_unit * (rotation * v + translation);
  const geometry::MeshCheck check = geometry::check_mesh(replacement.mesh);
  const bool wound_inward = check.boundary_edges == 0 && check.non_manifold_edges == 0 &&
                            check.misoriented_edges == 0 && check.volume_m3 < 0.0;
  if (wound_inward)
    for (Eigen::Vector3i& t : replacement.mesh.triangles) std::swap(t[1], t[2]);
  return replacement;
}
}  // namespace eti::airway
