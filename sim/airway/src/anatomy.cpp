// The procedural neonatal anatomy: a term layout (ANATOMY.md) scaled to the preset, made of implicit solids, meshed
// by marching tetrahedra.
#include "eti/airway/anatomy.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "anatomy_layout.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_check.hpp"
#include "implicit.hpp"

namespace eti::airway {
using Eigen::Vector3d;
namespace geometry = eti::geometry;

AnatomyParameters anatomy_parameters(PatientPreset preset, double tongue_scale) {
  if (!(tongue_scale >= 0.5 && tongue_scale <= 2.0))
    throw Error("anatomy: tongue scale " + std::to_string(tongue_scale) + " is outside [0.5, 2]");
  AnatomyParameters p;
  p.preset = preset;
  p.tongue_scale = tongue_scale;
  if (preset == PatientPreset::term) {
    // Term neonate, about 3.5 kg (ANATOMY.md gives each number's source).
    p.layout_scale = 1.0;
    p.mouth_opening_width_m = 0.025;
    p.oral_cavity_radius_m = 0.0085;
    p.pharynx_radius_m = 0.0055;
    p.glottis_length_m = 0.005;
    p.glottis_width_m = 0.003;
    p.trachea_inner_radius_m = 0.0028;
    p.trachea_length_m = 0.040;
    p.esophagus_inner_radius_m = 0.003;
    p.esophagus_length_m = 0.045;
    p.tongue_length_m = 0.034;
    p.tongue_width_m = 0.024;
    p.tongue_thickness_m = 0.013;
    p.epiglottis_length_m = 0.009;
    p.epiglottis_width_m = 0.007;
    p.epiglottis_thickness_m = 0.0015;
    p.wall_thickness_m = 0.0045;
    p.particle_spacing_m = 0.0014;
  } else {
    // Preterm, about 1.5 kg: the term layout scaled by 0.8 (tip-to-lip 7.5 vs 9.5 cm), smaller lumens.
    p.layout_scale = 0.8;
    p.mouth_opening_width_m = 0.020;
    p.oral_cavity_radius_m = 0.0068;
    p.pharynx_radius_m = 0.0045;
    p.glottis_length_m = 0.004;
    p.glottis_width_m = 0.0025;
    p.trachea_inner_radius_m = 0.0023;
    p.trachea_length_m = 0.032;
    p.esophagus_inner_radius_m = 0.0025;
    p.esophagus_length_m = 0.036;
    p.tongue_length_m = 0.027;
    p.tongue_width_m = 0.019;
    p.tongue_thickness_m = 0.0105;
    p.epiglottis_length_m = 0.0072;
    p.epiglottis_width_m = 0.0057;
    p.epiglottis_thickness_m = 0.0013;
    p.wall_thickness_m = 0.0038;
    p.particle_spacing_m = 0.0012;
  }
  const detail::AnatomyLayout layout = detail::make_layout(p);
  const auto path = [](std::initializer_list<Vector3d> points) {
    double length = 0.0;
    const Vector3d* previous = nullptr;
    for (const Vector3d& point : points) {
      if (previous != nullptr) length += (point - *previous).norm();
      previous = &point;
    }
    return length;
  };
  p.oral_depth_m = (layout.oropharynx - layout.lips).norm() + p.pharynx_radius_m;
  p.lips_to_glottis_m = path({layout.lips, layout.oropharynx, layout.tubes[2].centreline_m.front(), layout.glottis});
  p.jaw_hinge_to_lips_m = (layout.mandible_arch[layout.mandible_arch.size() / 2] - layout.jaw_hinge).norm();
  return p;
}

bool OrientedBox::contains(const Vector3d& world_point_m) const {
  const Vector3d local = pose.inverse_apply(world_point_m);
  return (local.cwiseAbs().array() <= half_extents_m.array()).all();
}

namespace detail {
double EllipsoidSolid::distance(const Vector3d& p) const { return implicit::ellipsoid(center_m, axes, semi_axes_m, p); }

namespace {
Eigen::Matrix3d frame_from(const Vector3d& first_axis, const Vector3d& second_hint) {
  const Vector3d a = first_axis.normalized();
  const Vector3d c = a.cross(second_hint).normalized();
  const Vector3d b = c.cross(a);
  Eigen::Matrix3d axes;
  axes << a, b, c;
  return axes;
}
}  // namespace

namespace {
// Layout points are given for the term neonate and scaled by the preset's layout scale.
Vector3d scaled(const AnatomyParameters& p, double x, double y, double z) {
  const double s = p.layout_scale;
  return Vector3d(s * x, s * y, s * z);
}

// The airway's centrelines: mouth, pharynx, larynx inlet, trachea, esophagus, and the vallecula's pocket.
void place_airway_tubes(const AnatomyParameters& p, AnatomyLayout& l) {
  const double s = p.layout_scale;
  const auto at = [&p](double x, double y, double z) { return scaled(p, x, y, z); };
  const Vector3d outside_lips = l.lips - 0.015 * s * l.oral_direction;
  const Vector3d larynx_inlet = at(0.001, 0.0, 0.0105);
  l.tubes.push_back({{outside_lips, l.lips, l.oropharynx}, p.oral_cavity_radius_m, p.wall_thickness_m + 0.0005});
  l.tubes.push_back({{l.oropharynx, at(0.0, 0.0, 0.0095), l.hypopharynx}, p.pharynx_radius_m, p.wall_thickness_m});
  l.tubes.push_back({{larynx_inlet, l.glottis}, 0.6 * p.pharynx_radius_m, p.wall_thickness_m});
  const Vector3d trachea_end = l.glottis + Vector3d(-p.trachea_length_m, 0.0, 0.001 * s);
  l.trachea_tube = l.tubes.size();
  l.tubes.push_back({{l.glottis, trachea_end}, p.trachea_inner_radius_m, 0.7 * p.wall_thickness_m});
  l.esophagus_tube = l.tubes.size();
  l.tubes.push_back({{l.hypopharynx, at(-0.024, 0.0, 0.0008),
                      at(-0.024, 0.0, 0.0008) + Vector3d(-p.esophagus_length_m + 0.012 * s, 0, 0)},
                     p.esophagus_inner_radius_m,
                     0.7 * p.wall_thickness_m});
  l.tubes.push_back({{at(0.0075, 0.0, 0.0185), at(0.0025, 0.0, 0.0175)}, 0.0022 * s, 0.6 * p.wall_thickness_m});
  l.distal_ends_m = {l.tubes[l.esophagus_tube].centreline_m.back(), l.tubes[l.trachea_tube].centreline_m.back()};
}

// Tongue: an ellipsoid on the caudal side (the mouth floor) of the oral lumen, long axis along the oral axis.
// Epiglottis: a thin leaf from its base (under the tongue base) up into the pharynx.
void place_tongue_and_epiglottis(const AnatomyParameters& p, AnatomyLayout& l) {
  const double s = p.layout_scale;
  const double t = p.tongue_scale;
  const Vector3d oral_middle = 0.5 * (l.lips + l.oropharynx) + 0.003 * s * l.oral_direction;
  l.tongue.semi_axes_m = 0.5 * t * Vector3d(p.tongue_length_m, p.tongue_width_m, p.tongue_thickness_m);
  l.tongue.axes = frame_from(l.oral_direction, Vector3d::UnitY());
  if (l.tongue.axes.col(2).dot(l.oral_caudal) < 0) l.tongue.axes.col(2) = -l.tongue.axes.col(2);
  // The dorsum sits 1.5 mm (scaled) past the oral centreline toward the palate.
  l.tongue.center_m = oral_middle + (l.tongue.semi_axes_m.z() - 0.0015 * s) * l.oral_caudal;
  l.tongue_gap = p.particle_spacing_m;

  const Vector3d epiglottis_base = scaled(p, -0.003, 0.0, 0.0168);
  const Vector3d epiglottis_tip_direction = Vector3d(0.009, 0.0, -0.004).normalized();
  l.epiglottis.center_m = epiglottis_base + 0.5 * p.epiglottis_length_m * epiglottis_tip_direction;
  l.epiglottis.axes = frame_from(epiglottis_tip_direction, Vector3d::UnitY());
  l.epiglottis.semi_axes_m =
      Vector3d(0.5 * p.epiglottis_length_m, 0.5 * p.epiglottis_width_m, 0.5 * p.epiglottis_thickness_m);
}

void place_soft_landmarks(const AnatomyParameters& p, AnatomyLayout& l) {
  const auto at = [&p](double x, double y, double z) { return scaled(p, x, y, z); };
  l.mouth_floor.center_m = at(0.008, 0.0, 0.035);
  l.mouth_floor.semi_axes_m = at(0.0065, 0.017, 0.012);
  l.cranium.center_m = at(0.058, 0.0, -0.002);
  l.cranium.semi_axes_m = at(0.052, 0.046, 0.043);
  l.uvula.center_m = l.oropharynx + at(0.0045, 0.0, -0.0015);
  l.uvula.axes = frame_from(Vector3d(0.3, 0.0, -1.0), Vector3d::UnitY());
  l.uvula.semi_axes_m = at(0.004, 0.0019, 0.0017);
  l.vallecula_patch.center_m = at(0.0045, 0.0, 0.0196);
  l.vallecula_patch.semi_axes_m = at(0.0035, 0.004, 0.0009);
}

// Upper gums: a horseshoe on the palate side of the oral lumen just inside the lips; the mandible's arch; the spine.
void place_bones(const AnatomyParameters& p, AnatomyLayout& l) {
  const double s = p.layout_scale;
  const auto at = [&p](double x, double y, double z) { return scaled(p, x, y, z); };
  const double arch_radius = 0.011 * s;
  const Vector3d palate_side = -l.oral_caudal;
  for (int i = -6; i <= 6; ++i) {
    const double angle = i * (75.0 / 6.0) * M_PI / 180.0;
    l.gum_arch.push_back(l.lips + (p.oral_cavity_radius_m - 0.001 * s) * palate_side +
                         (0.003 * s + arch_radius * (1.0 - std::cos(angle))) * l.oral_direction +
                         arch_radius * std::sin(angle) * Vector3d::UnitY());
  }
  l.gum_radius = 0.0022 * s;
  l.mandible_arch = {at(0.022, 0.026, 0.004), at(0.004, 0.025, 0.011),   at(0.0005, 0.016, 0.034),
                     at(0.0055, 0.0, 0.046),  at(0.0005, -0.016, 0.034), at(0.004, -0.025, 0.011),
                     at(0.022, -0.026, 0.004)};
  l.mandible_radius = 0.003 * s;
  l.spine = {at(-0.075, 0.0, -0.0125), at(-0.004, 0.0, -0.0125)};
  l.spine_radius = 0.0055 * s;
}
}  // namespace

AnatomyLayout make_layout(const AnatomyParameters& p) {
  AnatomyLayout l;
  l.parameters = p;
  const double s = p.layout_scale;
  const auto at = [&p](double x, double y, double z) { return scaled(p, x, y, z); };
  l.lips = at(0.030, 0.0, 0.050);
  l.oropharynx = at(0.016, 0.0, 0.014);
  l.hypopharynx = at(-0.014, 0.0, 0.004);
  l.glottis = at(-0.016, 0.0, 0.0145);
  l.jaw_hinge = at(0.022, 0.0, 0.004);
  l.oral_direction = (l.oropharynx - l.lips).normalized();
  l.oral_caudal = Vector3d(l.oral_direction.z(), 0.0, -l.oral_direction.x());
  if (l.oral_caudal.x() > 0) l.oral_caudal = -l.oral_caudal;
  l.tissue_cut_x = l.glottis.x() - 0.002 * s;
  place_airway_tubes(p, l);
  place_tongue_and_epiglottis(p, l);
  place_soft_landmarks(p, l);
  place_bones(p, l);

  // Glottis pivot points (seed fig. 5.14): anterior commissure and the two vocal processes.
  const double half_length = 0.5 * p.glottis_length_m;
  l.glottis_points = {l.glottis + Vector3d(0.0, 0.0, half_length),
                      l.glottis + Vector3d(0.0, 0.5 * p.glottis_width_m, -half_length),
                      l.glottis + Vector3d(0.0, -0.5 * p.glottis_width_m, -half_length)};
  l.vocal_fold_radius = 0.0007 * s;
  return l;
}

double AnatomyLayout::tube_lumen(const Vector3d& p) const {
  double d = std::numeric_limits<double>::infinity();
  for (const Tube& tube : tubes)
    d = implicit::unite(d, implicit::swept_sphere(tube.centreline_m, tube.lumen_radius_m, p));
  return d;
}

double AnatomyLayout::tube_walls(const Vector3d& p) const {
  double walls = std::numeric_limits<double>::infinity();
  for (const Tube& tube : tubes)
    walls = implicit::unite(walls, implicit::swept_sphere(tube.centreline_m, tube.lumen_radius_m + tube.wall_m, p));
  return walls;
}

double AnatomyLayout::lumen(const Vector3d& p) const {
  return patient_lumen ? patient_lumen->distance(p) : tube_lumen(p);
}

double AnatomyLayout::wall_outer(const Vector3d& p) const {
  if (!patient_lumen) return tube_walls(p);
  // The preset's thickness field: tube_walls - tube_lumen lies between minus the thickest and minus the thinnest tube
  // wall, and is exactly minus a tube's wall where that tube alone is nearest; so the patient's own lumen gives the
  // tubes' walls back.
  return patient_lumen->distance(p) + (tube_walls(p) - tube_lumen(p));
}

double AnatomyLayout::tissue(const Vector3d& p) const {
  double walls = wall_outer(p);
  walls = implicit::unite(walls, mouth_floor.distance(p));
  // The face ends at the lips: a plane through them, normal pointing out of the mouth.
  walls = implicit::intersect(walls, implicit::half_space(lips, -oral_direction, p));
  walls = implicit::subtract(walls, lumen(p));
  walls = implicit::subtract(walls, tongue_solid(p) - tongue_gap);
  walls = implicit::subtract(walls, epiglottis_solid(p) - tongue_gap);
  return walls;
}

double ReplacedSolid::distance(const Vector3d& p) const {
  const double sampled = grid->value(p);
  if (surface && std::abs(sampled) < exact_band_m) return surface->signed_distance(p);
  return sampled;
}

double AnatomyLayout::tongue_solid(const Vector3d& p) const {
  if (const ReplacedSolid* solid = replacement(Part::tongue)) return solid->distance(p);
  return tongue.distance(p);
}

double AnatomyLayout::epiglottis_solid(const Vector3d& p) const {
  if (const ReplacedSolid* solid = replacement(Part::epiglottis)) return solid->distance(p);
  return epiglottis.distance(p);
}

double AnatomyLayout::skull(const Vector3d& p) const {
  if (const ReplacedSolid* solid = replacement(Part::skull)) return solid->distance(p);
  double d = cranium.distance(p);
  if (patient_lumen)
    d = implicit::subtract(d, wall_outer(p) - 0.0008);
  else
    for (const Tube& tube : tubes)
      d = implicit::subtract(d,
                             implicit::swept_sphere(tube.centreline_m, tube.lumen_radius_m + tube.wall_m + 0.0008, p));
  d = implicit::subtract(d, mouth_floor.distance(p) - 0.0008);
  d = implicit::subtract(d, tongue_solid(p) - 0.002);
  d = implicit::subtract(d, neck(p) - 0.002);
  return d;
}

double AnatomyLayout::upper_gums(const Vector3d& p) const {
  if (const ReplacedSolid* solid = replacement(Part::upper_gums)) return solid->distance(p);
  return implicit::swept_sphere(gum_arch, gum_radius, p);
}
double AnatomyLayout::mandible(const Vector3d& p) const {
  if (const ReplacedSolid* solid = replacement(Part::mandible)) return solid->distance(p);
  return implicit::swept_sphere(mandible_arch, mandible_radius, p);
}
double AnatomyLayout::neck(const Vector3d& p) const {
  if (const ReplacedSolid* solid = replacement(Part::neck)) return solid->distance(p);
  return implicit::swept_sphere(spine, spine_radius, p);
}

double AnatomyLayout::part(Part part_id, const Vector3d& p) const {
  const auto cut = [&](double d, bool above) {
    return implicit::intersect(d, above ? tissue_cut_x - p.x() : p.x() - tissue_cut_x);
  };
  const auto shell = [&](const Tube& tube) {
    const double outer = implicit::swept_sphere(tube.centreline_m, tube.lumen_radius_m + tube.wall_m, p);
    return implicit::subtract(outer, implicit::swept_sphere(tube.centreline_m, tube.lumen_radius_m, p));
  };
  // Around a patient lumen: the walls below the cut, the trachea's where its centreline is the nearer one.
  const auto patient_wall = [&](const Tube& own, const Tube& other) {
    const double nearer =
        0.5 * (implicit::swept_sphere(own.centreline_m, 0.0, p) - implicit::swept_sphere(other.centreline_m, 0.0, p));
    return implicit::intersect(implicit::subtract(wall_outer(p), lumen(p)), nearer);
  };
  if (part_id != Part::body_tissue)
    if (const ReplacedSolid* solid = replacement(part_id)) return solid->distance(p);
  switch (part_id) {
    case Part::skull:
      return skull(p);
    case Part::upper_gums:
      return upper_gums(p);
    case Part::mandible:
      return mandible(p);
    case Part::neck:
      return neck(p);
    case Part::body_tissue:
      return cut(tissue(p), true);
    case Part::tongue:
      return tongue_solid(p);
    case Part::epiglottis:
      return epiglottis_solid(p);
    case Part::vallecula:
      return vallecula_patch.distance(p);
    case Part::uvula:
      return uvula.distance(p);
    case Part::glottis:
      return implicit::unite(implicit::swept_sphere({glottis_points[0], glottis_points[1]}, vocal_fold_radius, p),
                             implicit::swept_sphere({glottis_points[0], glottis_points[2]}, vocal_fold_radius, p));
    case Part::trachea:
      if (patient_lumen) return cut(patient_wall(tubes[trachea_tube], tubes[esophagus_tube]), false);
      return cut(implicit::subtract(shell(tubes[trachea_tube]), lumen(p)), false);
    case Part::esophagus:
      if (patient_lumen) return cut(patient_wall(tubes[esophagus_tube], tubes[trachea_tube]), false);
      return cut(implicit::subtract(shell(tubes[esophagus_tube]), lumen(p)), false);
    case Part::count:
      break;
  }
  throw Error("anatomy: unknown part");
}

Carrier AnatomyLayout::nearest_bone(const Vector3d& p) const {
  const double to_skull = std::min(skull(p), upper_gums(p));
  const double to_mandible = mandible(p);
  const double to_neck = neck(p);
  if (to_mandible <= to_skull && to_mandible <= to_neck) return Carrier::mandible;
  return to_skull <= to_neck ? Carrier::head : Carrier::table;
}
}  // namespace detail

double Anatomy::signed_distance(Part part_id, const Vector3d& point_m) const {
  if (part_id == Part::body_tissue) return layout->tissue(point_m);
  return layout->part(part_id, point_m);
}
double Anatomy::lumen_signed_distance(const Vector3d& point_m) const { return layout->lumen(point_m); }

std::optional<SweptSpheres> Anatomy::swept_spheres(Part part_id) const {
  if (layout->replacement(part_id)) return std::nullopt;
  switch (part_id) {
    case Part::upper_gums:
      return SweptSpheres{layout->gum_arch, layout->gum_radius};
    case Part::mandible:
      return SweptSpheres{layout->mandible_arch, layout->mandible_radius};
    case Part::neck:
      return SweptSpheres{layout->spine, layout->spine_radius};
    default:
      return std::nullopt;
  }
}

namespace {
eti::geometry::Aabb points_box(const std::vector<Vector3d>& points, double radius) {
  eti::geometry::Aabb box;
  for (const Vector3d& point : points) box.expand(point);
  return box.inflated(radius);
}
eti::geometry::Aabb ellipsoid_box(const detail::EllipsoidSolid& e) {
  return points_box({e.center_m}, e.semi_axes_m.maxCoeff());
}

}  // namespace

namespace detail {
eti::geometry::Aabb part_box(const AnatomyLayout& l, Part part) {
  if (const ReplacedSolid* solid = l.replacement(part)) return solid->mesh_bounds;
  eti::geometry::Aabb walls;
  for (const detail::Tube& tube : l.tubes)
    walls.expand(points_box(tube.centreline_m, tube.lumen_radius_m + tube.wall_m));
  walls.expand(ellipsoid_box(l.mouth_floor));
  if (l.patient_lumen) {
    // The walls around the patient's lumen, with the corner on the preset's lattice (the tissue's particles are the
    // lattice points of this box inside the walls): the preset's own lumen gives the preset's particles back.
    eti::geometry::Aabb around = l.patient_lumen->mesh_bounds.inflated(thickest_wall(l));
    around.expand(ellipsoid_box(l.mouth_floor));
    const double h = l.parameters.particle_spacing_m;
    const Eigen::Vector3d steps = ((walls.min - around.min) / h).array().ceil();
    around.min = walls.min - h * steps;
    walls = around;
  }
  if (l.patient_lumen && (part == Part::trachea || part == Part::esophagus)) {
    walls.max.x() = std::min(walls.max.x(), l.tissue_cut_x + 0.001);
    return walls;
  }
  switch (part) {
    case Part::skull:
      return ellipsoid_box(l.cranium);
    case Part::upper_gums:
      return points_box(l.gum_arch, l.gum_radius);
    case Part::mandible:
      return points_box(l.mandible_arch, l.mandible_radius);
    case Part::neck:
      return points_box(l.spine, l.spine_radius);
    case Part::body_tissue:
      return walls;
    case Part::tongue:
      return ellipsoid_box(l.tongue);
    case Part::epiglottis:
      return ellipsoid_box(l.epiglottis);
    case Part::vallecula:
      return ellipsoid_box(l.vallecula_patch);
    case Part::uvula:
      return ellipsoid_box(l.uvula);
    case Part::glottis:
      return points_box({l.glottis_points[0], l.glottis_points[1], l.glottis_points[2]}, l.vocal_fold_radius);
    case Part::trachea: {
      const auto& tube = l.tubes[l.trachea_tube];
      return points_box(tube.centreline_m, tube.lumen_radius_m + tube.wall_m);
    }
    case Part::esophagus: {
      const auto& tube = l.tubes[l.esophagus_tube];
      return points_box(tube.centreline_m, tube.lumen_radius_m + tube.wall_m);
    }
    case Part::count:
      break;
  }
  return walls;
}

double thickest_wall(const AnatomyLayout& layout) {
  double wall = 0.0;
  for (const Tube& tube : layout.tubes) wall = std::max(wall, tube.wall_m);
  return wall;
}

double local_wall(const AnatomyLayout& layout, const Vector3d& p) {
  if (layout.patient_lumen) return layout.tube_lumen(p) - layout.tube_walls(p);
  double best = std::numeric_limits<double>::infinity();
  double wall = layout.parameters.wall_thickness_m;
  for (const Tube& tube : layout.tubes) {
    const double d = implicit::swept_sphere(tube.centreline_m, tube.lumen_radius_m, p);
    if (d < best) {
      best = d;
      wall = tube.wall_m;
    }
  }
  return wall;
}

double carrier_region(const AnatomyLayout& layout, Carrier carrier, const Vector3d& p) {
  const double to_head = std::min(layout.skull(p), layout.upper_gums(p));
  const double to_mandible = layout.mandible(p);
  const double to_table = layout.neck(p);
  const double own = carrier == Carrier::head ? to_head : (carrier == Carrier::mandible ? to_mandible : to_table);
  const double others = carrier == Carrier::head       ? std::min(to_mandible, to_table)
                        : carrier == Carrier::mandible ? std::min(to_head, to_table)
                                                       : std::min(to_head, to_mandible);
  // Half the difference of distances: negative where this carrier's bone is the nearest.
  return 0.5 * (own - others);
}

double carrier_tissue(const AnatomyLayout& layout, Carrier carrier, const Vector3d& p) {
  return implicit::intersect(layout.tissue(p), carrier_region(layout, carrier, p));
}

double ett_wall(const AnatomyLayout& layout, Carrier carrier, const Vector3d& p, double pinned_layer_m,
                double bone_reach_m) {
  const double outer_layer = local_wall(layout, p) - pinned_layer_m - layout.lumen(p);
  const double to_bone = std::min({layout.skull(p), layout.upper_gums(p), layout.mandible(p), layout.neck(p)});
  return implicit::intersect(carrier_tissue(layout, carrier, p), implicit::unite(outer_layer, to_bone - bone_reach_m));
}
}  // namespace detail

namespace {
Carrier part_carrier(Part part) {
  switch (part) {
    case Part::skull:
    case Part::upper_gums:
    case Part::uvula:
      return Carrier::head;
    case Part::mandible:
    case Part::tongue:
      return Carrier::mandible;
    default:
      return Carrier::table;
  }
}

Landmarks make_landmarks(const detail::AnatomyLayout& l) {
  Landmarks m;
  const AnatomyParameters& p = l.parameters;
  m.mouth_entry_m = l.lips;
  m.upper_gum_m = l.gum_arch[l.gum_arch.size() / 2];
  m.glottis_points_m = l.glottis_points;
  m.glottis_center_m = l.glottis;
  m.epiglottis_tip_m = l.epiglottis.center_m + l.epiglottis.semi_axes_m.x() * l.epiglottis.axes.col(0);
  m.uvula_tip_m = l.uvula.center_m + l.uvula.semi_axes_m.x() * l.uvula.axes.col(0);
  m.oral_axis = {l.lips, l.oral_direction};
  m.pharyngeal_axis = {l.oropharynx, (l.hypopharynx - l.oropharynx).normalized()};
  const Vector3d inlet = l.tubes[2].centreline_m.front();
  m.laryngeal_axis = {l.glottis, (l.glottis - inlet).normalized()};
  const auto tube_box = [](const detail::Tube& tube, double from_start_m, double length_m) {
    const Vector3d a = tube.centreline_m.front();
    const Vector3d b = tube.centreline_m.back();
    const Vector3d axis = (b - a).normalized();
    OrientedBox box;
    box.pose.position = a + (from_start_m + 0.5 * length_m) * axis;
    box.pose.orientation = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitX(), axis);
    box.half_extents_m = Vector3d(0.5 * length_m, tube.lumen_radius_m + 0.0005, tube.lumen_radius_m + 0.0005);
    return box;
  };
  const detail::Tube& trachea = l.tubes[l.trachea_tube];
  m.airway_box = tube_box(trachea, 0.003 * p.layout_scale, 0.6 * p.trachea_length_m);
  // The esophagus box starts where the esophagus leaves the hypopharynx (its second centreline point).
  detail::Tube esophagus = l.tubes[l.esophagus_tube];
  esophagus.centreline_m.erase(esophagus.centreline_m.begin());
  m.esophagus_box = tube_box(esophagus, 0.0, 0.6 * p.esophagus_length_m);
  m.neck_joint_m = Vector3d::Zero();
  m.jaw_hinge_m = l.jaw_hinge;
  // Salivary duct openings: submandibular (either side of the frenulum, under the tongue tip) and parotid (cheeks).
  // Between the lower lip and the tongue tip (submandibular ducts), and high on the cheeks (parotid ducts), where
  // the tongue leaves the lumen open.
  const double s = p.layout_scale;
  const Vector3d under_tongue =
      l.lips + 0.0025 * s * l.oral_direction + (p.oral_cavity_radius_m - 0.002 * s) * l.oral_caudal;
  const Vector3d cheek = 0.5 * (l.lips + l.oropharynx) - 0.003 * s * l.oral_caudal;
  const double side = p.oral_cavity_radius_m - 0.0025 * s;
  m.salivary_glands_m = {under_tongue + Vector3d(0, 0.003 * s, 0), under_tongue - Vector3d(0, 0.003 * s, 0),
                         cheek + Vector3d(0, side, 0), cheek - Vector3d(0, side, 0)};
  return m;
}
}  // namespace

bool part_is_replaceable(Part part) { return part != Part::body_tissue && part != Part::count; }

namespace {
// A patient epiglottis' leaf frame: principal axes of its vertices (axis 2, the least spread, is the leaf's normal),
// axis 0 turned to point as the preset's base-to-tip axis, centred on and spanning the mesh's extents along them.
Vector3d vertex_mean(const geometry::MeshData& mesh) {
  Vector3d mean = Vector3d::Zero();
  for (const Vector3d& v : mesh.vertices) mean += v;
  return mean / static_cast<double>(std::max<std::size_t>(1, mesh.vertices.size()));
}

detail::EllipsoidSolid leaf_frame(const geometry::MeshData& mesh, const Vector3d& preset_tip_direction) {
  const Vector3d mean = vertex_mean(mesh);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Vector3d& v : mesh.vertices) covariance += (v - mean) * (v - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);  // eigenvalues ascending
  Eigen::Matrix3d axes;
  axes.col(0) = eigen.eigenvectors().col(2);
  if (axes.col(0).dot(preset_tip_direction) < 0.0) axes.col(0) = -axes.col(0);
  axes.col(2) = eigen.eigenvectors().col(0);
  axes.col(1) = axes.col(2).cross(axes.col(0));
  Vector3d low = Vector3d::Constant(std::numeric_limits<double>::infinity()), high = -low;
  for (const Vector3d& v : mesh.vertices) {
    const Vector3d local = axes.transpose() * (v - mean);
    low = low.cwiseMin(local);
    high = high.cwiseMax(local);
  }
  detail::EllipsoidSolid frame;
  frame.axes = axes;
  frame.center_m = mean + axes * (0.5 * (low + high));
  frame.semi_axes_m = 0.5 * (high - low);
  return frame;
}

// Checks a patient mesh (messages name the source and what to do), scales a tongue, and samples its distance on a
// grid at the particle spacing (as the body SDFs are; finer for a thin part), padded by three spacings: the
// pinned-to-bone reach is two, and farther out the distance only ranks which bone is nearest (the grid's over-estimate
// there gave the same particles as the mesh's exact distance on term-coarse with every part replaced).
//
// An airway lumen is sampled finer (at most 1 mm: the trachea is 2.3-2.8 mm in radius) and padded by the thickest wall
// as well: the walls' outer surface, the pinned layer and the skull's carving are all read from it. Its distance is
// exact to 15 mm (the farthest reader is the saliva's 10-mm lumen shell); beyond, +-15 mm: of the 477,000 nodes of
// term-coarse's own lumen, 59 % lie farther than 12 mm, and theirs were the slow queries.
constexpr double kPatientLumenExactReach_m = 0.015;
std::shared_ptr<const detail::ReplacedSolid> replaced_solid(PartReplacement& replacement,
                                                            const detail::AnatomyLayout& layout) {
  const AnatomyParameters& parameters = layout.parameters;
  const std::string what = replacement.airway_lumen
                               ? fmt::format("{}: the {} mesh", replacement.source, kAirwayLumenLabel)
                               : fmt::format("{}: the {} mesh", replacement.source, part_label(replacement.part));
  geometry::MeshData& mesh = replacement.mesh;
  if (replacement.part == Part::tongue && parameters.tongue_scale != 1.0) {
    const Vector3d centroid = vertex_mean(mesh);
    for (Vector3d& v : mesh.vertices) v = centroid + parameters.tongue_scale * (v - centroid);
  }
  const geometry::MeshCheck check = geometry::check_mesh(mesh);
  if (check.boundary_edges > 0)
    throw Error(fmt::format("{} is not watertight: {} boundary edges (holes); close it before export", what,
                            check.boundary_edges));
  if (check.non_manifold_edges > 0)
    throw Error(fmt::format("{} is not a manifold surface: {} edges shared by three or more triangles", what,
                            check.non_manifold_edges));
  if (check.misoriented_edges > 0)
    throw Error(fmt::format("{} is inconsistently wound: {} edges used twice in the same direction", what,
                            check.misoriented_edges));
  if (check.degenerate_triangles > 0)
    throw Error(fmt::format("{} has {} degenerate triangles (zero area or a repeated corner)", what,
                            check.degenerate_triangles));
  if (!(check.volume_m3 > 0.0))
    throw Error(fmt::format("{} is wound inward (volume {:.3g} m^3 <= 0)", what, check.volume_m3));
  geometry::Aabb box;
  for (const Vector3d& v : mesh.vertices) box.expand(v);
  const double extent_m = (box.max - box.min).maxCoeff();
  if (!(extent_m >= 0.001 && extent_m <= 0.3))
    throw Error(fmt::format("{} is {:.4g} m across in the anatomy frame, outside [1 mm, 30 cm]: check its units", what,
                            extent_m));
  mesh.triangle_labels.assign(mesh.triangles.size(), static_cast<std::int32_t>(replacement.part));
  auto solid = std::make_shared<detail::ReplacedSolid>();
  const auto surface = std::make_shared<const geometry::TriangleMesh>(mesh);
  solid->mesh_bounds = surface->bounds();
  geometry::SdfBuildOptions options;
  // A thin part (an epiglottis leaf 1.5 mm thick) would vanish between nodes a spacing apart: at least four nodes
  // across its thinnest extent.
  const double thinnest_m = 2.0 * leaf_frame(mesh, Vector3d::UnitX()).semi_axes_m.minCoeff();
  options.spacing_m = std::min(parameters.particle_spacing_m, 0.25 * thinnest_m);
  options.padding_m = 3.0 * parameters.particle_spacing_m;
  if (replacement.airway_lumen) {
    options.spacing_m = std::min(options.spacing_m, 0.001);
    options.padding_m += detail::thickest_wall(layout);
    options.max_distance_m = kPatientLumenExactReach_m;
  }
  options.threads = 2;  // the values do not depend on it
  solid->grid = geometry::build_signed_distance_grid(*surface, options);
  if (replacement.airway_lumen) {
    solid->surface = surface;
    solid->exact_band_m = options.spacing_m;
  }
  return solid;
}

// The centre of a patient lumen's distal end along a tube (trachea or esophagus): the mean of the vertices below the
// tissue cut, nearer that tube's centreline than the other's, within 1 mm of the farthest along the tube.
Vector3d end_cap_centre(const detail::AnatomyLayout& layout, const geometry::MeshData& lumen, std::size_t own,
                        std::size_t other) {
  const detail::Tube& tube = layout.tubes[own];
  const Vector3d start = tube.centreline_m.front();
  const Vector3d along = (tube.centreline_m.back() - start).normalized();
  std::vector<const Vector3d*> candidates;
  double farthest = -std::numeric_limits<double>::infinity();
  for (const Vector3d& v : lumen.vertices) {
    if (v.x() > layout.tissue_cut_x) continue;
    if (implicit::swept_sphere(tube.centreline_m, 0.0, v) >
        implicit::swept_sphere(layout.tubes[other].centreline_m, 0.0, v))
      continue;
    candidates.push_back(&v);
    farthest = std::max(farthest, (v - start).dot(along));
  }
  if (candidates.empty()) return tube.centreline_m.back();  // check_patient_lumen then names what is missing
  Vector3d sum = Vector3d::Zero();
  int count = 0;
  for (const Vector3d* v : candidates)
    if ((*v - start).dot(along) > farthest - 0.001) {
      sum += *v;
      ++count;
    }
  return sum / count;
}

// `point` moved along the lumen's distance gradient until it is at least `depth_m` inside (Newton steps on the
// signed distance, whose gradient is unit; a point already that deep stays where it is).
Vector3d into_lumen(const detail::AnatomyLayout& layout, Vector3d point, double depth_m) {
  constexpr double kStep_m = 1e-4;
  for (int iteration = 0; iteration < 8; ++iteration) {
    const double d = layout.lumen(point);
    if (d <= -depth_m) break;
    Vector3d gradient;
    for (int axis = 0; axis < 3; ++axis) {
      const Vector3d offset = kStep_m * Vector3d::Unit(axis);
      gradient[axis] = (layout.lumen(point + offset) - layout.lumen(point - offset)) / (2.0 * kStep_m);
    }
    if (!(gradient.norm() > 0.1)) break;  // a flat spot (the far field): check_patient_lumen names the duct
    point -= (d + depth_m + 1e-5) * gradient.normalized();
  }
  return point;
}

// The list's own errors (a part that cannot be replaced, a part or the lumen given twice), before any distance grid
// is sampled: a lumen's takes seconds.
void check_replacement_list(const std::vector<PartReplacement>& replacements) {
  std::array<bool, kPartCount> replaced{};
  bool lumen = false;
  for (const PartReplacement& replacement : replacements) {
    if (replacement.airway_lumen) {
      if (lumen) throw Error(fmt::format("{}: the {} is given twice", replacement.source, kAirwayLumenLabel));
      lumen = true;
      continue;
    }
    if (!part_is_replaceable(replacement.part))
      throw Error(
          fmt::format("{}: the part '{}' cannot be replaced by a mesh (replaceable: skull, upper_gums, mandible, "
                      "neck, tongue, vallecula, uvula, glottis, trachea, esophagus; the tissue follows an {} mesh)",
                      replacement.source, part_label(replacement.part), kAirwayLumenLabel));
    bool& seen = replaced[static_cast<std::size_t>(replacement.part)];
    if (seen)
      throw Error(fmt::format("{}: the part '{}' is replaced twice", replacement.source, part_label(replacement.part)));
    seen = true;
  }
}
}  // namespace

Anatomy build_anatomy(const AnatomyParameters& parameters, double mesh_cell_m,
                      std::vector<PartReplacement> replacements) {
  if (!(mesh_cell_m > 0.0)) throw Error("anatomy: mesh cell size must be > 0");
  Anatomy anatomy;
  anatomy.parameters = parameters;
  auto layout = std::make_shared<detail::AnatomyLayout>(detail::make_layout(parameters));
  check_replacement_list(replacements);
  std::array<std::optional<geometry::MeshData>, kPartCount> replaced_meshes;
  for (PartReplacement& replacement : replacements) {
    if (replacement.airway_lumen) {
      layout->patient_lumen = replaced_solid(replacement, *layout);
      layout->patient_lumen_source = replacement.source;
      layout->distal_ends_m = {end_cap_centre(*layout, replacement.mesh, layout->esophagus_tube, layout->trachea_tube),
                               end_cap_centre(*layout, replacement.mesh, layout->trachea_tube, layout->esophagus_tube)};
      continue;
    }
    const auto index = static_cast<std::size_t>(replacement.part);
    layout->replaced[index] = replaced_solid(replacement, *layout);
    if (replacement.part == Part::epiglottis)
      layout->epiglottis = leaf_frame(replacement.mesh, layout->epiglottis.axes.col(0));
    replaced_meshes[index] = std::move(replacement.mesh);
  }
  anatomy.layout = layout;
  for (int i = 0; i < kPartCount; ++i) {
    const Part part = static_cast<Part>(i);
    if (replaced_meshes[static_cast<std::size_t>(i)]) {
      anatomy.parts.push_back({part, part_carrier(part), std::move(*replaced_meshes[static_cast<std::size_t>(i)])});
      continue;
    }
    // Small parts get finer cells; the cranium (seen from outside only) coarser ones.
    const bool small = part == Part::glottis || part == Part::epiglottis || part == Part::vallecula ||
                       part == Part::uvula || part == Part::upper_gums;
    const double cell = small ? std::min(mesh_cell_m, 0.0005 * parameters.layout_scale)
                              : (part == Part::skull ? 2.0 * mesh_cell_m : mesh_cell_m);
    AnatomyPart piece;
    piece.part = part;
    piece.carrier = part_carrier(part);
    try {
      piece.mesh = implicit::marching_tetrahedra([&](const Vector3d& p) { return layout->part(part, p); },
                                                 detail::part_box(*layout, part), cell, i);
    } catch (const Error&) {
      if (!layout->patient_lumen) throw;
      // The walls follow the patient's lumen: one far from the preset's frame leaves a wall without tissue.
      throw Error(
          fmt::format("{}: the {} mesh leaves no {} (its walls lie around the lumen, labelled by the preset's "
                      "centrelines): register it to the preset's frame (eti scene export-meshes writes the "
                      "preset's lumen)",
                      layout->patient_lumen_source, kAirwayLumenLabel, part_label(part)));
    }
    anatomy.parts.push_back(std::move(piece));
  }
  anatomy.landmarks = make_landmarks(*layout);
  // The preset's salivary ducts open on the preset's lumen wall; a patient's wall is elsewhere, and a duct outside
  // the lumen would emit into the tissue: each is moved to 1 mm inside the lumen's nearest surface.
  if (layout->patient_lumen)
    for (Vector3d& duct : anatomy.landmarks.salivary_glands_m) duct = into_lumen(*layout, duct, 0.001);
  return anatomy;
}

geometry::MeshData airway_lumen_mesh(const Anatomy& anatomy, double cell_m) {
  if (!(cell_m > 0.0)) throw Error("anatomy: mesh cell size must be > 0");
  const detail::AnatomyLayout& layout = *anatomy.layout;
  geometry::Aabb box;
  if (layout.patient_lumen) {
    box = layout.patient_lumen->mesh_bounds;
  } else {
    for (const detail::Tube& tube : layout.tubes) box.expand(points_box(tube.centreline_m, tube.lumen_radius_m));
  }
  return implicit::marching_tetrahedra([&](const Vector3d& p) { return layout.lumen(p); }, box, cell_m,
                                       static_cast<std::int32_t>(Part::body_tissue));
}

void check_patient_lumen(const Anatomy& anatomy) {
  const detail::AnatomyLayout& layout = *anatomy.layout;
  if (!layout.patient_lumen) return;
  const Landmarks& marks = anatomy.landmarks;
  std::vector<std::pair<std::string, Vector3d>> inside{{"the mouth entry", marks.mouth_entry_m},
                                                       {"the glottis centre", marks.glottis_center_m},
                                                       {"the airway box centre", marks.airway_box.pose.position},
                                                       {"the esophagus box centre", marks.esophagus_box.pose.position}};
  for (std::size_t g = 0; g < marks.salivary_glands_m.size(); ++g)
    inside.emplace_back(fmt::format("salivary duct {}", g + 1), marks.salivary_glands_m[g]);
  for (const auto& [name, point] : inside) {
    const double d = layout.lumen(point);
    if (d < 0.0) continue;
    throw Error(fmt::format(
        "{}: the {} mesh leaves out {} ({:.1f}, {:.1f}, {:.1f} mm; {:.1f} mm outside it): register it to the preset's "
        "frame (eti scene export-meshes writes the preset's lumen) or give patient.landmarks_mm",
        layout.patient_lumen_source, kAirwayLumenLabel, name, 1e3 * point.x(), 1e3 * point.y(), 1e3 * point.z(),
        1e3 * d));
  }
}
}  // namespace eti::airway
