#pragma once
// Per-frame measurements (seed 5.7) as functions of poses, contacts, ray casts and landmarks. ProbeFrame maps 1:1
// onto the trial log's probes/* datasets (data-schema/trial-log-v1.json); ProbeExtras holds the values the views
// show but the log does not store.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "eti/interaction/rigid_layer.hpp"
#include "eti/interaction/sensor.hpp"
#include "eti/sim/state.hpp"

namespace eti::interaction {
/// One row of the probes group (names, units and types as in the schema).
struct ProbeFrame {
  std::uint8_t blade_in_mouth = 0;
  double gum_penetration_m = 0.0;
  double gum_force_N = 0.0;
  double insertion_depth_m = 0.0;
  double blade_pitch_rad = 0.0;
  double blade_yaw_rad = 0.0;
  double blade_roll_rad = 0.0;
  Eigen::Vector3d blade_tip_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d sightline_hit_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::int32_t sightline_label = -1;  // index into probes/labels (the scene's triangle label), -1: nothing hit
  double glottic_opening_frac = 0.0;  // 0..1 (the seed's percentage / 100)
  Eigen::Vector3d ett_tip_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d ett_tip_velocity_m_per_s = Eigen::Vector3d::Zero();
  std::uint8_t ett_in_mouth = 0;
  std::uint8_t ett_in_airway = 0;
  std::uint8_t ett_in_esophagus = 0;
  std::uint8_t blade_on_epiglottis = 0;
};

struct ProbeExtras {
  double gum_colour = 0.0;  // 0 green (no force) .. 1 red (at or above GumStiffness::red_force_N)
  double head_angle_rad = 0.0;
  double oral_pharyngeal_angle_rad = 0.0;
  double pharyngeal_laryngeal_angle_rad = 0.0;
};

// ---------------------------------------------------------------------------------------------- gum contact
/// Upper-gum tissue as a linear spring of the scene's gum stiffness (schema::TissueStiffness::gum_N_per_m, the one
/// the haptic soft force uses for the gums; data-schema/scene-v1.md gives its source). The colour saturates red at
/// `red_force_N` (the seed tuned its colour map by eye with a neonatologist; 8 N is ours, chosen to match the seed's
/// force range, tables 5.4-5.6).
struct GumStiffness {
  double stiffness_N_per_m;
  double red_force_N = 8.0;
};

struct GumProbe {
  double penetration_m = 0.0;
  double force_N = 0.0;
  double colour = 0.0;  // 0 green .. 1 red
  std::int32_t contacts = 0;
  /// The gums' force on the blade (world): force_N along the deepest contact's normal, out of the gums.
  Eigen::Vector3d force_on_blade_N = Eigen::Vector3d::Zero();
};

/// Seed 5.7: for each contact of the proxy with the gum mesh, the corresponding point on the kinematic instrument
/// (the proxy's contact point carried by the kinematic pose) minus the contact point, against the surface normal;
/// penetration when it points into the gum. When it does not, the kinematic instrument is translated so its blade
/// tip meets the proxy's, and the test repeated. The deepest contact wins.
GumProbe gum_probe(std::span<const RigidContact> contacts, std::int32_t gum_mesh, const Pose& kinematic_pose,
                   const Pose& proxy_pose, const Eigen::Vector3d& blade_tip_local_m, const GumStiffness& gum);
double gum_force_N(double penetration_m, const GumStiffness& gum);
double gum_colour(double force_N, const GumStiffness& gum);
/// RGB in 0..1 for a colour value (green -> red through yellow).
Eigen::Vector3d gum_colour_rgb(double colour);

// ---------------------------------------------------------------------------------------------- sight line
enum class Structure { glottis, uvula, epiglottis, esophagus, other };
const char* structure_name(Structure structure);

struct SightLine {
  bool hit = false;
  Eigen::Vector3d point_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::int32_t mesh = -1;
  std::int32_t triangle = -1;
  std::int32_t label = -1;
  double distance_m = 0.0;
};
/// The ray from the blade light (`light_world`: origin at the light, looking along its +x) to the first static
/// triangle within `max_distance_m`.
SightLine sight_line(const RigidLayer& layer, const Pose& light_world, double max_distance_m = 0.25);

// ---------------------------------------------------------------------------------------------- glottis
/// The three pivots of seed fig. 5.14: top and bottom end the long axis; the third fixes the plane.
struct GlottisPivots {
  Eigen::Vector3d top_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d side_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d bottom_m = Eigen::Vector3d::Zero();
};
/// Seed 5.7: the sight line meets the glottis plane; (hit - bottom) projected on the long axis, divided by the long
/// diameter, clamped to [0, 1]. 0 when the line is parallel to the plane or meets it behind the light.
/// Throws eti::Error for coincident or collinear pivots.
double glottic_opening_fraction(const GlottisPivots& pivots, const Eigen::Vector3d& origin_m,
                                const Eigen::Vector3d& unit_direction);

// ---------------------------------------------------------------------------------------------- blade
/// Depth of `point_m` past the mouth entry along the unit oral axis pointing into the mouth; 0 outside.
double insertion_depth_m(const Eigen::Vector3d& point_m, const Eigen::Vector3d& mouth_entry_m,
                         const Eigen::Vector3d& into_mouth);
/// Depth of `point_m` into the airway along `path_m`, a polyline from the lips inward: the arc length from its first
/// point to its point nearest `point_m` (the first such point when several are as near). Throws eti::Error for a
/// path of fewer than two points.
double airway_depth_m(const Eigen::Vector3d& point_m, std::span<const Eigen::Vector3d> path_m);
struct BladeAngles {
  double yaw_rad = 0.0;
  double pitch_rad = 0.0;
  double roll_rad = 0.0;
};
/// The blade's orientation in the head frame, intrinsic Z-Y-X (yaw about z, then pitch about y, then roll about x).
BladeAngles blade_angles_in_head(const Pose& head_pose, const Pose& blade_pose);
/// The head frame as the operator faces it: the anatomy's head frame has x toward the top of the head, so a blade
/// inserted straight into the mouth points along -x and its yaw sits at +-pi, where tremor wraps it between +pi and
/// -pi (fake peaks and rocking in the features). Turned half a turn about the head's z axis, a straight blade has
/// yaw 0; pitch and roll are unchanged. Pass this as `head_pose` to blade_angles_in_head.
Pose operator_view_of_head(const Pose& head_pose);
/// True when a PBD contact pairs one of `tip_shapes` with a particle in [first, first + count).
bool shapes_touch_particles(std::span<const eti::sim::Contact> contacts, std::span<const std::int32_t> tip_shapes,
                            std::int32_t first_particle, std::int32_t particle_count);

// ---------------------------------------------------------------------------------------------- ETT
struct OrientedRegion {
  Pose pose;
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& point_m) const {
    return (pose.inverse_apply(point_m).cwiseAbs() - half_extents_m).maxCoeff() <= 0.0;
  }
};
/// Particles of [first, first + count) inside `region`.
std::int32_t particles_inside(const OrientedRegion& region, std::span<const Eigen::Vector3d> positions_m,
                              std::int32_t first_particle, std::int32_t particle_count);
struct EttTip {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
};
/// Mean position and velocity of the tip particles (the tube's last ring). Throws eti::Error for none or one out of
/// range.
EttTip ett_tip(std::span<const Eigen::Vector3d> positions_m, std::span<const Eigen::Vector3d> velocities_m_per_s,
               std::span<const std::int32_t> tip_particles);
enum class EttPlacement { neither, airway, esophagus };
struct EttRegions {
  OrientedRegion airway;
  OrientedRegion esophagus;
};
/// The tip ring decides: airway when more tip particles are in the airway box than the esophagus box (and at least
/// one), esophagus the other way round, else neither.
EttPlacement ett_placement(const EttRegions& regions, std::span<const Eigen::Vector3d> positions_m,
                           std::span<const std::int32_t> tip_particles);

// ---------------------------------------------------------------------------------------------- head and axes
/// Signed rotation of the head from its initial (natural) pose about `unit_axis` (the neck joint's axis), rad.
double head_angle_rad(const Pose& initial_head, const Pose& current_head, const Eigen::Vector3d& unit_axis);
/// Angle between two lines (directions of either sign), in [0, pi/2].
double axis_angle_rad(const Eigen::Vector3d& a, const Eigen::Vector3d& b);
}  // namespace eti::interaction
