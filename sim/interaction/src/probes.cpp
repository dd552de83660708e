#include "eti/interaction/probes.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "eti/common/error.hpp"

namespace eti::interaction {
namespace {
// Penetration of the kinematic instrument at a contact: its point corresponding to the proxy's contact point,
// against the outward normal of the gum (negative dot: inside).
double penetration_at(const RigidContact& contact, const Pose& kinematic, const Pose& proxy) {
  const Eigen::Vector3d corresponding = kinematic.apply(proxy.inverse_apply(contact.point_on_proxy_m));
  return -contact.normal.dot(corresponding - contact.point_on_mesh_m);
}
}  // namespace

double gum_force_N(double penetration_m, const GumStiffness& gum) {
  return gum.stiffness_N_per_m * std::max(0.0, penetration_m);
}
double gum_colour(double force_N, const GumStiffness& gum) {
  return gum.red_force_N > 0.0 ? std::clamp(force_N / gum.red_force_N, 0.0, 1.0) : 0.0;
}
Eigen::Vector3d gum_colour_rgb(double colour) {
  const double c = std::clamp(colour, 0.0, 1.0);
  // Green (0,1,0) -> yellow (1,1,0) -> red (1,0,0).
  return c < 0.5 ? Eigen::Vector3d(2.0 * c, 1.0, 0.0) : Eigen::Vector3d(1.0, 2.0 * (1.0 - c), 0.0);
}

GumProbe gum_probe(std::span<const RigidContact> contacts, std::int32_t gum_mesh, const Pose& kinematic_pose,
                   const Pose& proxy_pose, const Eigen::Vector3d& blade_tip_local_m, const GumStiffness& gum) {
  GumProbe probe;
  // The kinematic instrument moved so its blade tip meets the proxy's (for contacts where the plain displacement
  // points outwards, e.g. the proxy is held back by bone elsewhere).
  Pose tip_aligned = kinematic_pose;
  tip_aligned.position += proxy_pose.apply(blade_tip_local_m) - kinematic_pose.apply(blade_tip_local_m);
  Eigen::Vector3d deepest_normal = Eigen::Vector3d::Zero();
  for (const RigidContact& contact : contacts) {
    if (contact.mesh != gum_mesh) continue;
    ++probe.contacts;
    double depth = penetration_at(contact, kinematic_pose, proxy_pose);
    if (depth <= 0.0) depth = penetration_at(contact, tip_aligned, proxy_pose);
    if (depth > probe.penetration_m) {
      probe.penetration_m = depth;
      deepest_normal = contact.normal;
    }
  }
  probe.force_N = gum_force_N(probe.penetration_m, gum);
  probe.colour = gum_colour(probe.force_N, gum);
  probe.force_on_blade_N = probe.force_N * deepest_normal;
  return probe;
}

const char* structure_name(Structure structure) {
  switch (structure) {
    case Structure::glottis:
      return "glottis";
    case Structure::uvula:
      return "uvula";
    case Structure::epiglottis:
      return "epiglottis";
    case Structure::esophagus:
      return "esophagus";
    case Structure::other:
      return "other";
  }
  return "other";
}

SightLine sight_line(const RigidLayer& layer, const Pose& light_world, double max_distance_m) {
  SightLine line;
  const Eigen::Vector3d direction = light_world.rotate(Eigen::Vector3d::UnitX()).normalized();
  const auto hit = layer.ray_cast(light_world.position, direction, max_distance_m);
  if (!hit) return line;
  line.hit = true;
  line.point_m = hit->point_m;
  line.mesh = hit->mesh;
  line.triangle = hit->triangle;
  line.label = hit->label;
  line.distance_m = hit->distance_m;
  return line;
}

double glottic_opening_fraction(const GlottisPivots& pivots, const Eigen::Vector3d& origin_m,
                                const Eigen::Vector3d& unit_direction) {
  const Eigen::Vector3d long_axis = pivots.top_m - pivots.bottom_m;
  const double diameter = long_axis.norm();
  const Eigen::Vector3d normal = long_axis.cross(pivots.side_m - pivots.bottom_m);
  if (!(diameter > 0.0) || !(normal.norm() > 1e-12 * diameter * diameter))
    throw eti::Error("glottic opening: the three glottis pivots are coincident or collinear");
  const double facing = normal.dot(unit_direction);
  if (std::abs(facing) < 1e-12 * normal.norm()) return 0.0;
  const double t = normal.dot(pivots.bottom_m - origin_m) / facing;
  if (t < 0.0) return 0.0;
  const Eigen::Vector3d intersection = origin_m + t * unit_direction;
  const double visible = (intersection - pivots.bottom_m).dot(long_axis / diameter);
  return std::clamp(visible / diameter, 0.0, 1.0);
}

double insertion_depth_m(const Eigen::Vector3d& point_m, const Eigen::Vector3d& mouth_entry_m,
                         const Eigen::Vector3d& into_mouth) {
  return std::max(0.0, (point_m - mouth_entry_m).dot(into_mouth));
}

double airway_depth_m(const Eigen::Vector3d& point_m, std::span<const Eigen::Vector3d> path_m) {
  if (path_m.size() < 2) throw eti::Error("airway depth: the path needs at least two points");
  double best_distance = std::numeric_limits<double>::infinity(), best_depth = 0.0, walked = 0.0;
  for (std::size_t i = 0; i + 1 < path_m.size(); ++i) {
    const Eigen::Vector3d segment = path_m[i + 1] - path_m[i];
    const double length = segment.norm();
    const double along = length > 0.0 ? std::clamp((point_m - path_m[i]).dot(segment) / length, 0.0, length) : 0.0;
    const double distance = (point_m - (path_m[i] + (length > 0.0 ? along / length : 0.0) * segment)).norm();
    if (distance < best_distance) {
      best_distance = distance;
      best_depth = walked + along;
    }
    walked += length;
  }
  return best_depth;
}

BladeAngles blade_angles_in_head(const Pose& head_pose, const Pose& blade_pose) {
  const Eigen::Matrix3d r = (head_pose.orientation.conjugate() * blade_pose.orientation).toRotationMatrix();
  BladeAngles angles;
  angles.yaw_rad = std::atan2(r(1, 0), r(0, 0));
  angles.pitch_rad = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  angles.roll_rad = std::atan2(r(2, 1), r(2, 2));
  return angles;
}

Pose operator_view_of_head(const Pose& head_pose) {
  Pose facing = head_pose;
  facing.orientation =
      head_pose.orientation * Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()));
  return facing;
}

bool shapes_touch_particles(std::span<const eti::sim::Contact> contacts, std::span<const std::int32_t> tip_shapes,
                            std::int32_t first_particle, std::int32_t particle_count) {
  for (const eti::sim::Contact& contact : contacts) {
    if (contact.particle < first_particle || contact.particle >= first_particle + particle_count) continue;
    if (std::find(tip_shapes.begin(), tip_shapes.end(), contact.shape) != tip_shapes.end()) return true;
  }
  return false;
}

std::int32_t particles_inside(const OrientedRegion& region, std::span<const Eigen::Vector3d> positions_m,
                              std::int32_t first_particle, std::int32_t particle_count) {
  if (first_particle < 0 || particle_count < 0 ||
      static_cast<std::size_t>(first_particle) + static_cast<std::size_t>(particle_count) > positions_m.size())
    throw eti::Error("probes: particle range outside the state");
  std::int32_t inside = 0;
  for (std::int32_t i = first_particle; i < first_particle + particle_count; ++i)
    inside += region.contains(positions_m[static_cast<std::size_t>(i)]) ? 1 : 0;
  return inside;
}

EttTip ett_tip(std::span<const Eigen::Vector3d> positions_m, std::span<const Eigen::Vector3d> velocities_m_per_s,
               std::span<const std::int32_t> tip_particles) {
  if (tip_particles.empty()) throw eti::Error("probes: the ETT tip needs at least one particle");
  EttTip tip;
  for (std::int32_t particle : tip_particles) {
    if (particle < 0 || static_cast<std::size_t>(particle) >= positions_m.size() ||
        static_cast<std::size_t>(particle) >= velocities_m_per_s.size())
      throw eti::Error(fmt::format("probes: ETT tip particle {} outside the state", particle));
    tip.position_m += positions_m[static_cast<std::size_t>(particle)];
    tip.velocity_m_per_s += velocities_m_per_s[static_cast<std::size_t>(particle)];
  }
  tip.position_m /= static_cast<double>(tip_particles.size());
  tip.velocity_m_per_s /= static_cast<double>(tip_particles.size());
  return tip;
}

EttPlacement ett_placement(const EttRegions& regions, std::span<const Eigen::Vector3d> positions_m,
                           std::span<const std::int32_t> tip_particles) {
  int airway = 0, esophagus = 0;
  for (std::int32_t particle : tip_particles) {
    if (particle < 0 || static_cast<std::size_t>(particle) >= positions_m.size())
      throw eti::Error(fmt::format("probes: ETT tip particle {} outside the state", particle));
    const Eigen::Vector3d& p = positions_m[static_cast<std::size_t>(particle)];
    airway += regions.airway.contains(p) ? 1 : 0;
    esophagus += regions.esophagus.contains(p) ? 1 : 0;
  }
  if (airway > esophagus) return EttPlacement::airway;
  if (esophagus > airway) return EttPlacement::esophagus;
  return EttPlacement::neither;
}

double head_angle_rad(const Pose& initial_head, const Pose& current_head, const Eigen::Vector3d& unit_axis) {
  Eigen::Quaterniond relative = current_head.orientation * initial_head.orientation.conjugate();
  if (relative.w() < 0.0) relative.coeffs() = -relative.coeffs();
  return 2.0 * std::atan2(relative.vec().dot(unit_axis), relative.w());
}

double axis_angle_rad(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double cosine = std::abs(a.normalized().dot(b.normalized()));
  return std::acos(std::clamp(cosine, 0.0, 1.0));
}
}  // namespace eti::interaction
