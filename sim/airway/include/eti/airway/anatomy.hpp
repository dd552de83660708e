#pragma once
// Procedural, parametric neonatal airway anatomy (dimensions and sources: sim/airway/ANATOMY.md).
//
// Coordinates (the scene's world at rest, all controls 0): metres, z up (anterior: the patient lies supine on the
// table, face up), x cranial (from the feet toward the head), y to the patient's left. The origin is the neck joint
// (the head's pivot, near the atlanto-occipital joint). Gravity in the built-in scenes is -z.
//
// Every part is an implicit solid (signed distance, negative inside); its render mesh is extracted from it by
// marching tetrahedra, so every mesh is closed and outward. Particles are the lattice points inside the implicit.
#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "eti/airway/parts.hpp"
#include "eti/geometry/pose.hpp"
#include "eti/geometry/triangle_mesh.hpp"

namespace eti::airway {
using Pose = eti::geometry::Pose;

enum class PatientPreset { term, preterm };

/// The numbers the anatomy is built from (see ANATOMY.md for what each is and where it comes from).
struct AnatomyParameters {
  PatientPreset preset = PatientPreset::term;
  double lips_to_glottis_m = 0.0;       // along the airway centreline
  double mouth_opening_width_m = 0.0;   // inter-commissural width
  double oral_depth_m = 0.0;            // lips to posterior pharyngeal wall
  double oral_cavity_radius_m = 0.0;    // lumen radius of the oral cavity
  double pharynx_radius_m = 0.0;        // lumen radius of the oro/hypopharynx
  double glottis_length_m = 0.0;        // anterior commissure to vocal processes
  double glottis_width_m = 0.0;         // between the vocal processes (open)
  double trachea_inner_radius_m = 0.0;  // subglottic / tracheal lumen radius
  double trachea_length_m = 0.0;
  double esophagus_inner_radius_m = 0.0;
  double esophagus_length_m = 0.0;
  double tongue_length_m = 0.0;  // tip to base
  double tongue_width_m = 0.0;
  double tongue_thickness_m = 0.0;
  double epiglottis_length_m = 0.0;
  double epiglottis_width_m = 0.0;
  double epiglottis_thickness_m = 0.0;
  double wall_thickness_m = 0.0;     // soft tissue around the lumen
  double jaw_hinge_to_lips_m = 0.0;  // mandible length (condyle to symphysis)
  double tongue_scale = 1.0;         // difficulty: multiplies the tongue's three sizes
  double layout_scale = 1.0;         // positions of the term layout are multiplied by this
  double particle_spacing_m = 0.0;   // lattice spacing of the soft bodies' particles
};

/// Preset numbers; throws eti::Error for a tongue_scale outside [0.5, 2].
AnatomyParameters anatomy_parameters(PatientPreset preset, double tongue_scale = 1.0);

/// A line with a pivot point (seed fig. 5.5: the oral, pharyngeal and laryngeal axes).
struct Axis {
  Eigen::Vector3d pivot_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // unit
};

/// An oriented box: local box [-half_extents, +half_extents] placed by `pose`.
struct OrientedBox {
  Pose pose;
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& world_point_m) const;
  /// Centre of the box's -x face: where a tube's box (its long axis along local x) begins, e.g. the esophageal
  /// entrance of `Landmarks::esophagus_box`.
  Eigen::Vector3d entry_m() const { return pose.position - half_extents_m.x() * pose.rotate(Eigen::Vector3d::UnitX()); }
};

/// Points and frames named by the features, probes and views (rest, world = the anatomy frame above).
struct Landmarks {
  Eigen::Vector3d mouth_entry_m = Eigen::Vector3d::Zero();  // centre of the lips' opening
  Eigen::Vector3d upper_gum_m = Eigen::Vector3d::Zero();    // midline of the maxillary alveolar ridge
  /// The glottis pivot points (seed fig. 5.14): anterior commissure, left and right vocal processes.
  std::array<Eigen::Vector3d, 3> glottis_points_m{};
  Eigen::Vector3d glottis_center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d epiglottis_tip_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d uvula_tip_m = Eigen::Vector3d::Zero();
  Axis oral_axis, pharyngeal_axis, laryngeal_axis;
  OrientedBox airway_box;     // trachea below the glottis: an ETT tip inside it is in the airway
  OrientedBox esophagus_box;  // upper esophagus: an ETT tip inside it is esophageal
  Eigen::Vector3d neck_joint_m = Eigen::Vector3d::Zero();  // head pivot (origin)
  Eigen::Vector3d jaw_hinge_m = Eigen::Vector3d::Zero();   // mandible hinge axis point (axis along y)
  std::vector<Eigen::Vector3d> salivary_glands_m;          // emitter positions (submandibular, sublingual ducts)
};

/// Which rigid frame a part (or landmark) rides on.
enum class Carrier { table, head, mandible };

/// One labelled part: a closed, outward mesh with every triangle labelled with `part`.
struct AnatomyPart {
  Part part = Part::body_tissue;
  Carrier carrier = Carrier::table;  // bones: the frame they are rigid on; soft parts: the frame nearest to them
  eti::geometry::MeshData mesh;
};

namespace detail {
struct AnatomyLayout;  // the implicit solids (src/anatomy_layout.hpp)
}

/// A solid that is the union of a sphere swept along a polyline: a chain of capsules, whose surface the part's mesh
/// only approximates.
struct SweptSpheres {
  std::vector<Eigen::Vector3d> polyline_m;
  double radius_m = 0.0;
};

struct Anatomy {
  AnatomyParameters parameters;
  std::shared_ptr<const detail::AnatomyLayout> layout;
  std::vector<AnatomyPart> parts;  // one per Part value, in enum order
  Landmarks landmarks;
  /// Signed distance (m, negative inside) of a part's solid at a rest point. body_tissue is the tissue around the
  /// lumen (the lumen itself is outside it); the other parts are their own solids.
  double signed_distance(Part part, const Eigen::Vector3d& point_m) const;
  /// Signed distance of the lumen (mouth, pharynx, larynx, trachea, esophagus): negative inside the open airway.
  /// A patient's lumen (PartReplacement::airway_lumen): within 15 mm of its surface, +-15 mm farther out.
  double lumen_signed_distance(const Eigen::Vector3d& point_m) const;
  const AnatomyPart& part(Part part) const { return parts[static_cast<std::size_t>(part)]; }
  /// The exact solid of the procedural upper gums, mandible and neck (swept spheres, rest frame); nothing for other
  /// parts or one a patient mesh replaced.
  std::optional<SweptSpheres> swept_spheres(Part part) const;
};

/// A patient-specific surface in place of a procedural part: a mesh in the anatomy frame (metres), e.g. a
/// segmentation (read_patient_mesh in patient_mesh.hpp turns a scene's file into one).
///
/// With `airway_lumen` set (part body_tissue) the mesh is the patient's airway lumen instead: the air space of the
/// mouth, pharynx, larynx, trachea and esophagus, closed beyond the lips and at the distal ends (what a CT
/// segmentation gives by thresholding the air). The body tissue is then grown around it at the preset's wall
/// thickness field, and the trachea and esophagus walls below the glottis are split by the nearer preset centreline.
struct PartReplacement {
  Part part = Part::tongue;
  eti::geometry::MeshData mesh;
  std::string source;         // names it in messages (the file name)
  bool airway_lumen = false;  // the mesh is the airway lumen the body tissue surrounds (part: body_tissue)
};

/// A scene's label of the airway lumen mesh (not a part: nothing renders it; it shapes the body tissue).
inline constexpr std::string_view kAirwayLumenLabel = "airway_lumen";

/// The parts a mesh can replace: the bones (skull, upper_gums, mandible, neck), the tongue, the epiglottis, and the
/// labelled surfaces skinned to the tissue (vallecula, uvula, glottis, trachea, esophagus). body_tissue is not: its
/// shape follows from an airway lumen mesh (PartReplacement::airway_lumen).
bool part_is_replaceable(Part part);

/// The closed, outward surface of the anatomy's airway lumen (the patient's where one was given), marched at
/// `cell_m`, in the anatomy frame; what a patient lumen is registered against.
eti::geometry::MeshData airway_lumen_mesh(const Anatomy& anatomy, double cell_m);

/// Throws eti::Error naming the lumen's file when a patient airway lumen leaves out a landmark that must lie in the
/// open airway: the mouth entry, the glottis centre, the centres of the outcome boxes, the salivary ducts (which
/// build_anatomy has moved to 1 mm inside a patient lumen). Does nothing for the procedural lumen.
void check_patient_lumen(const Anatomy& anatomy);

/// Builds the anatomy. `mesh_cell_m` is the marching-tetrahedra cell (smaller: finer meshes); > 0. Each replacement's
/// mesh becomes that part's render mesh and its solid (particles, SDFs, bone distances); the tongue's is scaled about
/// its centroid by parameters.tongue_scale; the epiglottis' leaf frame (and so its tip landmark) becomes its mesh's
/// principal axes. The other landmarks and the outcome boxes stay the preset's, but for the salivary ducts, which move
/// to 1 mm inside a patient airway lumen. Throws eti::Error naming the source for a part that cannot be replaced or
/// is given twice, and for a mesh that is open, non-manifold, inconsistently wound, inward, has degenerate triangles,
/// or is not 1 mm - 30 cm across.
Anatomy build_anatomy(const AnatomyParameters& parameters, double mesh_cell_m = 0.0015,
                      std::vector<PartReplacement> replacements = {});
}  // namespace eti::airway
