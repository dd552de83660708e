#include "eti/airway/patient_mesh.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_check.hpp"
#include "eti/geometry/mesh_io.hpp"

namespace eti::airway {
PartReplacement read_patient_mesh(const schema::PatientMesh& patient_mesh) {
  const std::string source =
      patient_mesh.file_name.empty() ? "patient mesh of '" + patient_mesh.part + "'" : patient_mesh.file_name;
  const bool airway_lumen = patient_mesh.part == kAirwayLumenLabel;
  const std::optional<Part> part = airway_lumen ? Part::body_tissue : part_from_label(patient_mesh.part);
  if (!part)
    throw Error(fmt::format("{}: '{}' is not a part label (nor {})", source, patient_mesh.part, kAirwayLumenLabel));
  const std::optional<geometry::MeshFormat> format = geometry::mesh_format_from_name(patient_mesh.format);
  if (!format) throw Error(fmt::format("{}: unknown mesh format '{}'", source, patient_mesh.format));
  PartReplacement replacement;
  replacement.part = *part;
  replacement.airway_lumen = airway_lumen;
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

void apply_patient_landmarks(Landmarks& landmarks, const schema::PatientLandmarks& patient) {
  const auto vector = [](const schema::PatientLandmarks::Point& p) { return Eigen::Vector3d(p[0], p[1], p[2]); };
  if (patient.glottis_points_m) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < 3; ++i) {
      landmarks.glottis_points_m[i] = vector((*patient.glottis_points_m)[i]);
      centre += landmarks.glottis_points_m[i] / 3.0;
    }
    landmarks.glottis_center_m = centre;
  }
  if (patient.epiglottis_tip_m) landmarks.epiglottis_tip_m = vector(*patient.epiglottis_tip_m);
  if (patient.uvula_tip_m) landmarks.uvula_tip_m = vector(*patient.uvula_tip_m);
  if (patient.mouth_entry_m) landmarks.mouth_entry_m = vector(*patient.mouth_entry_m);
  if (patient.upper_gum_m) landmarks.upper_gum_m = vector(*patient.upper_gum_m);
  const auto box = [&](const schema::PatientLandmarks::TubeBox& tube) {
    const Eigen::Vector3d from = vector(tube.from_m), to = vector(tube.to_m);
    OrientedBox out;
    out.pose.position = 0.5 * (from + to);
    out.pose.orientation = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), to - from);
    out.half_extents_m = Eigen::Vector3d(0.5 * (to - from).norm(), tube.radius_m, tube.radius_m);
    return out;
  };
  if (patient.airway_box_m) landmarks.airway_box = box(*patient.airway_box_m);
  if (patient.esophagus_box_m) landmarks.esophagus_box = box(*patient.esophagus_box_m);
}
}  // namespace eti::airway
