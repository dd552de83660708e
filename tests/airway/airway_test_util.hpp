#pragma once
// Scenes shared by the airway tests (built once per test process).
#include <algorithm>
#include <functional>
#include <string>

#include "eti/airway/scene.hpp"
#include "eti/geometry/mesh_io.hpp"
#include "eti/schema/scene.hpp"
#include "eti/sim/step.hpp"

namespace eti::airway::testing {
inline schema::SceneDescription builtin(const char* name) {
  return schema::parse_scene(schema::builtin_scene_text(name), name);
}
inline const AirwayScene& term_scene() {
  static const AirwayScene scene = build_airway_scene(builtin("term-default"));
  return scene;
}
/// A scene file shipped in scenes/ (not built in), read strictly.
inline schema::SceneDescription shipped_scene(const std::string& name) {
  const std::string path = std::string(ETI_SOURCE_DIR) + "/scenes/" + name + ".json";
  return schema::parse_scene(schema::load_scene_text(path), path);
}
/// scenes/term-coarse.json: the term scene on a 2 mm lattice (about a third of the particles), for the dynamic tests.
inline const AirwayScene& coarse_term_scene() {
  static const AirwayScene scene = build_airway_scene(shipped_scene("term-coarse"));
  return scene;
}

/// A mesh in the anatomy frame (m) as a patient's file holds it: in mm, scaled about its centroid, shifted by
/// `file_offset_mm` (which the registration undoes), unlabelled.
inline schema::PatientMesh as_patient_file(const geometry::MeshData& mesh_m, const std::string& label,
                                           geometry::MeshFormat format, const Eigen::Vector3d& file_offset_mm,
                                           double scale_about_centroid = 1.0) {
  geometry::MeshData file = mesh_m;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : file.vertices) centroid += v;
  centroid /= static_cast<double>(file.vertices.size());
  for (Eigen::Vector3d& v : file.vertices)
    v = 1e3 * (centroid + scale_about_centroid * (v - centroid)) - file_offset_mm;
  file.triangle_labels.clear();
  schema::PatientMesh patient;
  patient.part = label;
  patient.file_name = label + "." + std::string(geometry::mesh_format_name(format));
  patient.format = std::string(geometry::mesh_format_name(format));
  patient.bytes = geometry::write_mesh(file, format);
  patient.metres_per_unit = 1e-3;
  patient.registration[3] = file_offset_mm.x();
  patient.registration[7] = file_offset_mm.y();
  patient.registration[11] = file_offset_mm.z();
  return patient;
}
inline schema::PatientMesh as_patient_file(const geometry::MeshData& mesh_m, Part part, geometry::MeshFormat format,
                                           const Eigen::Vector3d& file_offset_mm, double scale_about_centroid = 1.0) {
  return as_patient_file(mesh_m, std::string(part_label(part)), format, file_offset_mm, scale_about_centroid);
}

/// term-coarse with its own airway lumen (exported at 0.75 mm, read back from a binary STL in mm) as a patient's.
inline const AirwayScene& coarse_term_lumen_scene() {
  static const AirwayScene scene = [] {
    schema::SceneDescription description = shipped_scene("term-coarse");
    const geometry::MeshData lumen = airway_lumen_mesh(coarse_term_scene().anatomy, 0.00075);
    description.version = "1.2";
    description.patient_meshes = {
        as_patient_file(lumen, std::string(kAirwayLumenLabel), geometry::MeshFormat::stl, {-4.0, 2.0, 7.0})};
    return build_airway_scene(description);
  }();
  return scene;
}

/// Largest distance of the particles in [first, first + count) from where they were in `reference`.
inline double max_displacement(const sim::State& state, const std::vector<Eigen::Vector3d>& reference,
                               std::int32_t first, std::int32_t count) {
  double worst = 0.0;
  for (std::int32_t i = first; i < first + count; ++i)
    worst = std::max(worst,
                     (state.positions_m[static_cast<std::size_t>(i)] - reference[static_cast<std::size_t>(i)]).norm());
  return worst;
}

/// Active saliva particles more than a lattice spacing outside the lumen (in the head's rest frame for the mouth, in
/// the table's for the rest: the nearer of the two); `deepest_m`, when given, rises to the largest such distance.
inline int saliva_outside_lumen(const AirwayScene& scene, const sim::State& state, double* deepest_m = nullptr) {
  const Pose& head = state.frame_poses[static_cast<std::size_t>(scene.frames.head)];
  const Pose& table = state.frame_poses[static_cast<std::size_t>(scene.frames.table)];
  int outside = 0;
  for (std::int32_t i = scene.bodies.saliva.first; i < scene.bodies.saliva.end(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!state.particle_active[k]) continue;
    const double d = std::min(scene.anatomy.lumen_signed_distance(head.inverse_apply(state.positions_m[k])),
                              scene.anatomy.lumen_signed_distance(table.inverse_apply(state.positions_m[k])));
    if (deepest_m != nullptr) *deepest_m = std::max(*deepest_m, d);
    if (d > scene.anatomy.parameters.particle_spacing_m) ++outside;
  }
  return outside;
}

/// Steps `frames` frames with the tools and controls `drive(frame)` returns; fails the test on a solver failure.
inline bool run(const AirwayScene& scene, sim::State& state, int frames,
                const std::function<std::pair<Controls, InstrumentPoses>(int)>& drive,
                const std::function<void(const sim::State&)>& after_each = {}) {
  for (int f = 0; f < frames; ++f) {
    const auto [controls, tools] = drive(f);
    if (sim::step(scene.model, state, make_step_inputs(scene, state, controls, tools)) != sim::SolverStatus::ok)
      return false;
    if (after_each) after_each(state);
  }
  return true;
}
}  // namespace eti::airway::testing
