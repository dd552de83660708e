#pragma once
// Instrument geometry in each instrument's own frame (the pose a sensor drives).
//
// Laryngoscope frame: origin at the blade heel (where blade meets handle), +x along the blade toward its tip, +z
// along the handle (the handle rises from the heel), y completes the right-handed frame. The blade's lower
// (tongue-facing) side is toward -z.
// ETT frame: origin at the connector end, the tube lies along +x at rest, tip at x = length.
// Suction frame: origin at the catheter's proximal end, +x toward the tip.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"
#include "eti/geometry/shapes.hpp"

namespace eti::airway {
using Pose = eti::geometry::Pose;

struct PlacedCapsule {
  eti::geometry::Capsule capsule;
  Pose local_pose;  // capsule frame (axis on local x) in the instrument frame
};

enum class BladeSize { miller_0, miller_1 };

struct LaryngoscopeGeometry {
  BladeSize blade = BladeSize::miller_1;
  std::string blade_name;  // "miller-0" | "miller-1"
  double blade_length_m = 0.0;
  double blade_width_m = 0.0;
  double handle_length_m = 0.0;
  /// The seed's three capsules (5.5): [0] handle, [1] proximal blade, [2] distal blade. They collide with tissue,
  /// tongue and epiglottis particles, not the ETT.
  std::vector<PlacedCapsule> capsules;
  /// The blade thickened by this much: the blade SDF that collides only with the ETT.
  double ett_blade_thickening_m = 0.0;
  /// The light and camera at the blade tip, looking along the pose's +x (the sight line), in the scope frame.
  Pose tip_camera;
  Eigen::Vector3d tip_m = Eigen::Vector3d::Zero();  // distal end of the blade, scope frame
};

/// Miller blade dimensions (ANATOMY.md: Miller 0 is 75 mm long, Miller 1 is 102 mm, working length inside the mouth
/// shorter by the heel; widths 10 / 12 mm).
LaryngoscopeGeometry laryngoscope_geometry(BladeSize blade);
/// "miller-0" | "miller-1"; throws eti::Error otherwise.
BladeSize blade_from_name(const std::string& name);

/// The endotracheal tube as a soft particle tube (ANATOMY.md gives the material numbers).
struct EttGeometry {
  double inner_diameter_m = 0.0;
  double outer_diameter_m = 0.0;
  double length_m = 0.0;            // simulated length (connector to tip)
  double youngs_modulus_Pa = 0.0;   // PVC of a neonatal tube
  double second_moment_m4 = 0.0;    // I = pi (D^4 - d^4) / 64
  double particle_spacing_m = 0.0;  // along the centreline
  double mass_per_length_kg_per_m = 0.0;
  int connector_particles = 0;  // first rings, bound to the ETT connector frame
  /// Bending compliance of one particle triple (XPBD, rad/(N m)): alpha = spacing / (E I).
  double bending_compliance() const { return particle_spacing_m / (youngs_modulus_Pa * second_moment_m4); }
};

/// Geometry of an ETT of inner diameter `inner_diameter_mm` in [2, 4]; throws eti::Error otherwise.
EttGeometry ett_geometry(double inner_diameter_mm);

struct SuctionGeometry {
  double outer_diameter_m = 0.0;  // 8 Fr catheter
  double length_m = 0.0;
  Eigen::Vector3d tip_m = Eigen::Vector3d::Zero();  // suction frame
  double removal_radius_m = 0.0;                    // saliva within this of the tip is removed while suction is on
};
SuctionGeometry suction_geometry();
}  // namespace eti::airway
