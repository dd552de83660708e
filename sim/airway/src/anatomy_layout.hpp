#pragma once
// The implicit solids of the procedural anatomy (rest pose, metres; frame in anatomy.hpp).
#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "eti/airway/anatomy.hpp"
#include "eti/geometry/sdf_grid.hpp"
#include "eti/geometry/triangle_mesh.hpp"

namespace eti::airway::detail {
struct Tube {
  std::vector<Eigen::Vector3d> centreline_m;
  double lumen_radius_m = 0.0;
  double wall_m = 0.0;  // soft tissue around the lumen
};

struct EllipsoidSolid {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns: local axes
  Eigen::Vector3d semi_axes_m = Eigen::Vector3d::Ones();
  double distance(const Eigen::Vector3d& p) const;
};

/// A patient mesh standing in for a part's implicit solid: its signed distance sampled on a padded grid (the scene
/// build asks millions of times); beyond the grid, the grid's continuous over-estimate (value at the box plus the
/// distance to it), which keeps the sign and only ranks far-away bones.
struct ReplacedSolid {
  std::shared_ptr<const eti::geometry::SignedDistanceGrid> grid;
  eti::geometry::Aabb mesh_bounds;
  /// Within `exact_band_m` of the surface (by the grid) the mesh's own signed distance, when `surface` is kept: an
  /// airway lumen's lattice rows that lie on its surface fall on the side the mesh puts them (the grid's interpolation
  /// moves a 3-mm tube's surface by ~0.04 mm).
  std::shared_ptr<const eti::geometry::TriangleMesh> surface;
  double exact_band_m = 0.0;
  double distance(const Eigen::Vector3d& p) const;
};

struct AnatomyLayout {
  AnatomyParameters parameters;
  // Key points.
  Eigen::Vector3d lips, oropharynx, hypopharynx, glottis, jaw_hinge;
  Eigen::Vector3d oral_direction;  // lips toward oropharynx (unit)
  Eigen::Vector3d oral_caudal;     // unit, perpendicular to oral_direction in the sagittal plane, toward the chin
  double tissue_cut_x = 0.0;       // body_tissue above, trachea/esophagus walls below
  // Lumen tubes: oral, pharynx, larynx (vestibule), trachea, esophagus, vallecula.
  std::vector<Tube> tubes;
  std::size_t trachea_tube = 0, esophagus_tube = 0;
  /// The distal ends of the esophagus' and the trachea's lumens (in that order), where saliva leaves the scene: the
  /// tubes' last centreline points, or the centres of a patient lumen's end caps.
  std::array<Eigen::Vector3d, 2> distal_ends_m;
  /// The epiglottis' frame is its leaf's: axis 0 from base to tip, axis 2 the leaf's normal (a patient epiglottis: the
  /// principal axes of its mesh, axis 0 pointing as the preset's; its semi-axes half the mesh's extents).
  EllipsoidSolid tongue, epiglottis, mouth_floor, cranium, uvula, vallecula_patch;
  std::vector<Eigen::Vector3d> gum_arch, mandible_arch, spine;
  double gum_radius = 0.0, mandible_radius = 0.0, spine_radius = 0.0;
  std::array<Eigen::Vector3d, 3> glottis_points;
  double vocal_fold_radius = 0.0;
  double tongue_gap = 0.0;  // clearance of the tongue's bed in the tissue
  /// Patient meshes in place of parts (null: the procedural solid). Every solid function below consults it.
  std::array<std::shared_ptr<const ReplacedSolid>, kPartCount> replaced{};
  const ReplacedSolid* replacement(Part part) const { return replaced[static_cast<std::size_t>(part)].get(); }
  /// A patient's airway lumen in place of the tubes' (null: the tubes). The walls then grow outward from it at the
  /// preset's thickness field (tube_walls - tube_lumen, which is minus one tube's wall where that tube is alone).
  std::shared_ptr<const ReplacedSolid> patient_lumen;
  std::string patient_lumen_source;  // its file, for messages

  /// The open airway: the patient lumen's solid, else the tubes'.
  double lumen(const Eigen::Vector3d& p) const;
  /// The procedural tubes' lumen and their outer wall surfaces (union of swept spheres).
  double tube_lumen(const Eigen::Vector3d& p) const;
  double tube_walls(const Eigen::Vector3d& p) const;
  /// The outer surface of the walls around the lumen (negative inside it, lumen included).
  double wall_outer(const Eigen::Vector3d& p) const;
  double tongue_solid(const Eigen::Vector3d& p) const;
  double epiglottis_solid(const Eigen::Vector3d& p) const;
  /// All soft tissue walls (what the tissue particles fill and the body SDF is made of), without the tongue bed.
  double tissue(const Eigen::Vector3d& p) const;
  double skull(const Eigen::Vector3d& p) const;
  double upper_gums(const Eigen::Vector3d& p) const;
  double mandible(const Eigen::Vector3d& p) const;
  double neck(const Eigen::Vector3d& p) const;
  double part(Part part, const Eigen::Vector3d& p) const;
  /// Which rigid frame holds the tissue at p: the nearest bone.
  Carrier nearest_bone(const Eigen::Vector3d& p) const;
};

AnatomyLayout make_layout(const AnatomyParameters& parameters);
/// Bounds of a part's solid (conservative).
eti::geometry::Aabb part_box(const AnatomyLayout& layout, Part part);
/// Bounds of all tissue walls.
inline eti::geometry::Aabb tissue_bounds(const AnatomyLayout& layout) { return part_box(layout, Part::body_tissue); }
/// The thickest wall of the tubes.
double thickest_wall(const AnatomyLayout& layout);
/// Wall thickness at p: of the tube nearest to p; around a patient lumen, the thickness field (tube_lumen -
/// tube_walls, between the thinnest and the thickest tube wall).
double local_wall(const AnatomyLayout& layout, const Eigen::Vector3d& p);
/// Where `carrier`'s bone is the nearest (negative there): half the difference of the distances to the bones.
double carrier_region(const AnatomyLayout& layout, Carrier carrier, const Eigen::Vector3d& p);
/// The tissue whose nearest bone is `carrier` (outside it elsewhere).
double carrier_tissue(const AnatomyLayout& layout, Carrier carrier, const Eigen::Vector3d& p);
/// The rigid part of `carrier`'s tissue (negative inside): farther than (local wall - pinned_layer_m) from the lumen,
/// or nearer than bone_reach_m to bone. The free tissue between it and the lumen is not in it.
double ett_wall(const AnatomyLayout& layout, Carrier carrier, const Eigen::Vector3d& p, double pinned_layer_m,
                double bone_reach_m);
}  // namespace eti::airway::detail
