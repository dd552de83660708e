#pragma once
// The rigid-body layer (seed 3.7, 5.5, fig. 5.10), on Bullet: static collision meshes of the bones / inward offset
// body (refitted when head, jaw or table move) and a dynamic proxy instrument made of capsules that follows the
// kinematic (sensor-driven) instrument through a 6-DOF damped spring, so it stays outside what the kinematic one
// penetrates. It reports the proxy's contacts and answers ray casts against the static meshes.
//
// Bullet is single precision; poses and points cross the boundary in double and are rounded to float inside.
// Created only when a scene asks for it (construct one); every Bullet object is owned here.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"
#include "eti/geometry/triangle_mesh.hpp"
#include "eti/interaction/sensor.hpp"

namespace eti::interaction {
/// A capsule of the instrument in its local frame: axis along the capsule's local x (like geometry::Capsule).
struct InstrumentCapsule {
  Pose local_pose;
  double radius_m = 0.0;
  double half_length_m = 0.0;
};

/// The proxy's spring to the kinematic instrument, as a natural frequency and damping ratio so the gains scale
/// with the proxy's mass and inertia: F = m w^2 (p_kin - p) + 2 z m w (v_kin - v), tau = I (w^2 theta + 2 z w dw).
struct CouplingGains {
  double frequency_Hz = 25.0;
  double damping_ratio = 1.0;
};

struct RigidLayerSettings {
  double fixed_step_s = 1e-3;  // Bullet steps at this fixed size; step(dt) takes round(dt / h) of them
  double proxy_mass_kg = 0.1;
  CouplingGains coupling;
  Coupling mode = Coupling::virtual_spring;  // direct: the proxy is placed at the kinematic pose (no dynamics)
  /// Penetration into a blocking mesh beyond which the proxy counts as colliding (its pose is then not recorded as
  /// the last non-colliding one). Also the test's bound on how deep the proxy may sink while held against bone.
  double allowed_penetration_m = 1e-3;
  /// Contacts are reported for separations up to this (a touching blade reports a small positive distance).
  double contact_report_distance_m = 5e-4;
  /// Capsule-vs-mesh contacts in closed form (segment-triangle closest points); false: Bullet's GJK per triangle,
  /// which gives the same contacts several times slower (kept for cross-checks).
  bool closed_form_capsule_contacts = true;
  /// With closed-form contacts, each capsule keeps the triangles within reach plus this slack and reuses the list
  /// while its core's ends have moved less than the slack (the contacts are the same bit for bit); 0: none.
  double triangle_cache_slack_m = 2e-3;
};

/// What a static mesh is for: blocking meshes (bones, offset body) push the proxy back; sensing meshes (upper gums,
/// anatomy surfaces for the sight line) report contacts and ray hits but exert nothing.
enum class MeshRole { blocking, sensing };

struct RigidContact {
  std::int32_t mesh = -1;      // id from add_static_mesh
  std::int32_t triangle = -1;  // triangle of that mesh
  std::int32_t label = -1;     // the triangle's label (-1 unlabelled)
  std::int32_t capsule = -1;   // instrument capsule index
  Eigen::Vector3d point_on_mesh_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_on_proxy_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, from the mesh towards the proxy
  double distance_m = 0.0;                           // signed separation (< 0 penetrating)
};

/// Everything of the layer that changes over a trial: the proxy body as Bullet holds it (single precision, so a
/// restore gives the same bits) and the kinematic instrument. The collision world itself (broadphase pairs, contact
/// manifolds, triangle caches) is a cache: every step() rebuilds it from this state and the static meshes, so a layer
/// restored from a RigidLayerState continues exactly as the one it was taken from.
struct RigidLayerTrack {
  Pose kinematic_previous, kinematic_current, kinematic_target, last_non_colliding;
  Eigen::Vector3d kinematic_velocity_m_per_s = Eigen::Vector3d::Zero();
  std::uint64_t step_count = 0;
};
struct RigidLayerState {
  std::array<float, 12> proxy_transform{};  // basis row-major (9), then origin (3)
  std::array<float, 3> proxy_linear_velocity_m_per_s{};
  std::array<float, 3> proxy_angular_velocity_rad_per_s{};
  RigidLayerTrack track;  // the kinematic instrument and the proxy's last non-colliding pose
};

struct RigidRayHit {
  std::int32_t mesh = -1;
  std::int32_t triangle = -1;
  std::int32_t label = -1;
  double distance_m = 0.0;
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
};

class RigidLayer {
 public:
  /// Throws eti::Error for no capsules, non-positive sizes or mass, or a non-positive step.
  RigidLayer(std::vector<InstrumentCapsule> capsules, const RigidLayerSettings& settings, const Pose& initial_pose);
  ~RigidLayer();
  RigidLayer(const RigidLayer&) = delete;
  RigidLayer& operator=(const RigidLayer&) = delete;

  /// Adds a static mesh (world coordinates); returns its id. Labels follow MeshData::triangle_labels.
  std::int32_t add_static_mesh(const eti::geometry::MeshData& mesh, MeshRole role, std::string name);
  /// Adds a static chain of capsules (world coordinates): a sphere of `radius_m` swept along `polyline_m`, one
  /// capsule per segment, every one labelled `label`. It shares the meshes' ids, roles, poses, contacts (`triangle`
  /// is then the segment) and ray casts; it only moves rigidly (update_static_mesh_vertices refuses it). Capsule
  /// against capsule is one closed-form contact where a fine mesh of the same solid gives hundreds.
  std::int32_t add_static_capsules(const std::vector<Eigen::Vector3d>& polyline_m, double radius_m, MeshRole role,
                                   std::string name, std::int32_t label);
  /// New vertex positions for a mesh (same count and order, e.g. skinned from PBD clusters after a head, jaw or
  /// table move): refits its BVH in place. Throws eti::Error on a count mismatch or non-finite vertex.
  void update_static_mesh_vertices(std::int32_t mesh, std::span<const Eigen::Vector3d> vertices_m);
  /// Places a mesh rigidly (its vertices are then relative to this pose).
  void set_static_mesh_pose(std::int32_t mesh, const Pose& pose);
  std::size_t static_mesh_count() const;
  const std::string& static_mesh_name(std::int32_t mesh) const;

  /// The kinematic instrument's pose at the end of the next step (from the sensor); interpolated over the substeps.
  void set_kinematic_target(const Pose& pose);
  /// Advances by round(dt / fixed_step) fixed steps (at least one), then gathers contacts. Deterministic: the same
  /// calls give the same bits.
  void step(double dt_s);
  /// Places the proxy at `pose` with zero velocity (e.g. at the start of a trial).
  void reset_proxy(const Pose& pose);
  /// The layer's changing state (see RigidLayerState) and its restore; contacts() are those of the last step and are
  /// not part of it (the next step recomputes them).
  RigidLayerState state() const;
  void restore(const RigidLayerState& state);

  const Pose& kinematic_pose() const;
  Eigen::Vector3d kinematic_linear_velocity_m_per_s() const;
  Pose proxy_pose() const;
  Eigen::Vector3d proxy_linear_velocity_m_per_s() const;
  Eigen::Vector3d proxy_angular_velocity_rad_per_s() const;
  /// The proxy's pose at the end of the last step in which it did not penetrate a blocking mesh beyond the allowed
  /// depth: where the PBD layer places the blade's collision capsules (seed fig. 5.10).
  const Pose& last_non_colliding_proxy_pose() const;
  /// Instrument capsules placed at `instrument_pose` (world), for the PBD layer.
  std::vector<InstrumentCapsule> capsules_at(const Pose& instrument_pose) const;
  const std::vector<InstrumentCapsule>& capsules() const;

  /// The proxy's contacts at the end of the last step (blocking and sensing meshes).
  const std::vector<RigidContact>& contacts() const;
  /// Deepest penetration (>= 0) of the proxy into a blocking mesh at the end of the last step.
  double max_blocking_penetration_m() const;
  /// Called once per contact at the end of every step.
  void set_contact_callback(std::function<void(const RigidContact&)> callback);

  /// First static-mesh hit along `unit_direction` within `max_distance_m`; `mesh_filter` >= 0 restricts to one mesh.
  std::optional<RigidRayHit> ray_cast(const Eigen::Vector3d& origin_m, const Eigen::Vector3d& unit_direction,
                                      double max_distance_m, std::int32_t mesh_filter = -1) const;

  double simulated_time_s() const;
  const RigidLayerSettings& settings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
}  // namespace eti::interaction
