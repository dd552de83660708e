#include "eti/airway/instruments.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "eti/common/error.hpp"

namespace eti::airway {
using Eigen::Vector3d;

namespace {
PlacedCapsule capsule_between(const Vector3d& a, const Vector3d& b, double radius_m) {
  PlacedCapsule placed;
  placed.capsule.radius_m = radius_m;
  placed.capsule.half_length_m = 0.5 * (b - a).norm();
  placed.local_pose.position = 0.5 * (a + b);
  placed.local_pose.orientation = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitX(), (b - a).normalized());
  return placed;
}
}  // namespace

BladeSize blade_from_name(const std::string& name) {
  if (name == "miller-0") return BladeSize::miller_0;
  if (name == "miller-1") return BladeSize::miller_1;
  throw Error("laryngoscope: unknown blade '" + name + "' (miller-0 or miller-1)");
}

LaryngoscopeGeometry laryngoscope_geometry(BladeSize blade) {
  LaryngoscopeGeometry g;
  g.blade = blade;
  g.blade_name = blade == BladeSize::miller_0 ? "miller-0" : "miller-1";
  g.blade_length_m = blade == BladeSize::miller_0 ? 0.075 : 0.102;
  g.blade_width_m = blade == BladeSize::miller_0 ? 0.010 : 0.012;
  g.handle_length_m = 0.10;
  // Three capsules (seed 5.5): handle, proximal blade, distal blade. The straight Miller blade rises slightly at the
  // tip; its flange is about half the width thick.
  const double half_thickness = 0.25 * g.blade_width_m;
  const Vector3d heel(0.0, 0.0, -half_thickness);
  const Vector3d middle(0.55 * g.blade_length_m, 0.0, -half_thickness);
  g.tip_m = Vector3d(g.blade_length_m, 0.0, -0.6 * half_thickness);
  g.capsules.push_back(capsule_between(Vector3d(0.0, 0.0, 0.012), Vector3d(0.0, 0.0, g.handle_length_m), 0.012));
  g.capsules.push_back(capsule_between(heel + Vector3d(0.004, 0, 0), middle, half_thickness + 0.0005));
  g.capsules.push_back(capsule_between(middle, g.tip_m - Vector3d(half_thickness, 0, 0), half_thickness));
  g.ett_blade_thickening_m = 0.0015;
  // Light and camera under the blade, 8 mm short of the tip, looking along the blade.
  g.tip_camera.position = Vector3d(g.blade_length_m - 0.008, 0.3 * g.blade_width_m, -2.0 * half_thickness);
  g.tip_camera.orientation = Eigen::Quaterniond::Identity();
  return g;
}

EttGeometry ett_geometry(double inner_diameter_mm) {
  if (!(inner_diameter_mm >= 2.0 && inner_diameter_mm <= 4.0))
    throw Error("ETT: inner diameter " + std::to_string(inner_diameter_mm) + " mm is outside [2, 4] mm");
  EttGeometry g;
  g.inner_diameter_m = inner_diameter_mm * 1e-3;
  // Outer diameter of neonatal PVC tubes: 2.5 -> 3.6, 3.0 -> 4.3, 3.5 -> 4.9 mm (wall ~0.55-0.7 mm).
  g.outer_diameter_m = g.inner_diameter_m + 2.0 * (0.00055 + 0.0003 * (inner_diameter_mm - 2.5));
  g.length_m = 0.12;
  g.youngs_modulus_Pa = 20e6;
  const double d4 = std::pow(g.inner_diameter_m, 4), big_d4 = std::pow(g.outer_diameter_m, 4);
  g.second_moment_m4 = M_PI * (big_d4 - d4) / 64.0;
  g.particle_spacing_m = 0.002;
  const double area = M_PI * 0.25 * (g.outer_diameter_m * g.outer_diameter_m - g.inner_diameter_m * g.inner_diameter_m);
  g.mass_per_length_kg_per_m = 1300.0 * area;
  g.connector_particles = 2 * 3;  // two rings of three
  return g;
}

SuctionGeometry suction_geometry() {
  SuctionGeometry g;
  g.outer_diameter_m = 0.0027;
  g.length_m = 0.10;
  g.tip_m = Vector3d(g.length_m, 0.0, 0.0);
  g.removal_radius_m = 0.004;
  return g;
}
}  // namespace eti::airway
