#pragma once
// The interaction layer wired to the ETI scene (eti_airway): the rigid layer holds the scene's render meshes (bones
// and upper gums blocking the proxy laryngoscope, every other part sensing, for contacts and the sight line) and
// follows the skeleton and the soft tissue every frame; the probes read the scene's landmarks.
//
// Per frame, in this fixed order (seed fig. 5.10):
//   1. update(state, sensor_scope_pose, dt): the rigid layer fetches the current meshes (rigid parts by their
//      frames, skinned parts by skinning from the PBD clusters) and steps the proxy toward the kinematic pose;
//   2. the caller steps the PBD scene with the laryngoscope at blade_pose_for_pbd() (the proxy's last non-colliding
//      pose);
//   3. measure(state_after_step): the probes of this frame.
#include <string>
#include <vector>

#include "eti/airway/scene.hpp"
#include "eti/interaction/probes.hpp"
#include "eti/interaction/rigid_layer.hpp"

namespace eti::interaction {
struct SceneInteractionSettings {
  RigidLayerSettings rigid;
  /// The gum colour's saturation (GumStiffness::red_force_N); the gums' stiffness is the scene's.
  double gum_red_force_N = 8.0;
  double sight_line_max_m = 0.25;
  /// Let the skinned (soft) meshes follow the PBD clusters; off: only rigid parts follow (sight line on rest tissue).
  bool follow_soft_tissue = true;
  /// A skinned mesh's collision copy is refitted only when one of its vertices has moved more than this since its
  /// last refit (a head, jaw or table move always does; the seed refits only then). Refitting a mesh's BVH costs
  /// ~100x skinning it, and between refits the sensing meshes lag the tissue by at most this distance. 0: every frame.
  double soft_refit_tolerance_m = 1e-3;
  /// The bones that are swept spheres (procedural upper gums, mandible, neck) collide as their exact capsule chains
  /// rather than their meshes. A mesh is a surface: a blade whose core got inside the 2.2-mm gums was held there by
  /// the walls and never pushed out (the expert trial measured no gum force at all), and a blade on the gums met
  /// ~290 of their 0.3-mm triangles per capsule and Bullet step (89 % of the rigid layer's narrowphase). false:
  /// the meshes (for cross-checks).
  bool capsule_bones = true;
};

Structure structure_of_part(eti::airway::Part part);

/// The probes that follow from the PBD state and the pose of the blade the PBD step used, the same for either
/// coupling: blade in mouth, insertion depth, blade angles and tip, glottic opening, epiglottis contact, ETT tip and
/// placement. The rigid layer's probes (gums, sight line) and the tube's velocity are left at their defaults.
ProbeFrame measure_state_probes(const eti::airway::AirwayScene& scene, const eti::sim::State& state, const Pose& blade);

/// What of the interaction layer changes over a trial: the rigid layer's state, the cluster frames each skinned
/// collision mesh was last refitted at (per layer mesh; empty for rigid parts), and the ETT tip of the last measure().
/// The meshes' vertices and BVHs follow from these.
struct SceneInteractionState {
  RigidLayerState rigid;
  std::vector<std::vector<Pose>> soft_mesh_frames_at_refit;
  bool have_previous_tip = false;
  Eigen::Vector3d previous_tip_m = Eigen::Vector3d::Zero();
  double previous_time_s = 0.0;
};

class SceneInteraction {
 public:
  /// Needs a scene with a laryngoscope; throws eti::Error otherwise. `state` places the meshes initially.
  SceneInteraction(const eti::airway::AirwayScene& scene, const eti::sim::State& state,
                   const SceneInteractionSettings& settings = {});

  /// Step 1 above. `scope_pose` is the kinematic laryngoscope (the calibrated sensor pose).
  void update(const eti::sim::State& state, const Pose& scope_pose, double dt_s);
  /// Where the PBD layer places the blade capsules (seed fig. 5.10).
  Pose blade_pose_for_pbd() const { return layer_.last_non_colliding_proxy_pose(); }
  /// Step 3 above: the probes of the frame (ETT velocity by finite difference between calls).
  ProbeFrame measure(const eti::sim::State& state);
  const ProbeExtras& extras() const { return extras_; }
  /// The upper gums' force on the blade at the last measure() (world; zero without gum contact), from the scene's gum
  /// stiffness as the gum-force probe: the gums' term of the haptic soft force.
  const Eigen::Vector3d& gum_force_on_blade_N() const { return gum_force_on_blade_N_; }
  /// Whether the proxy touched the gums at the last measure() (the gums are then a tissue in contact).
  bool gums_in_contact() const { return gums_in_contact_; }
  SceneInteractionState state() const;
  /// Continues from state(): re-skins and refits every skinned mesh at its saved frames. Throws eti::Error when the
  /// state does not fit this scene (mesh or cluster counts).
  void restore(const SceneInteractionState& state);
  /// probes/labels: the anatomy label names, indexed by ProbeFrame::sightline_label.
  static std::vector<std::string> label_names();

  RigidLayer& rigid_layer() { return layer_; }
  const RigidLayer& rigid_layer() const { return layer_; }
  std::int32_t mesh_of_part(eti::airway::Part part) const { return part_mesh_[static_cast<std::size_t>(part)]; }
  /// Skinned-mesh refits done so far and the number of chances (skinned meshes x updates), for benchmarks.
  std::uint64_t soft_mesh_refits() const { return soft_refits_; }
  std::uint64_t soft_mesh_updates() const { return soft_updates_; }

 private:
  void follow_meshes(const eti::sim::State& state);
  void measure_extras(const eti::sim::State& state);
  /// Whether skinned mesh `id` may have a vertex more than the tolerance from its last refit: a bound from its
  /// clusters' motion since then (see SoftMeshClusters), so most frames skip skinning it.
  bool may_need_refit(std::size_t id, const std::vector<Pose>& clusters) const;

  /// Per skinned layer mesh: the clusters its vertices follow, the farthest rest distance of such a vertex from each
  /// cluster's rest centre, and the cluster frames at the last refit. A vertex is a convex blend of its clusters'
  /// motions, so it has moved at most max_c (|R_c - R'_c| reach_c + |x_c - x'_c|) since the refit.
  struct SoftMeshClusters {
    std::vector<std::int32_t> clusters;
    std::vector<double> reach_m;
    std::vector<Pose> frames_at_refit;
  };
  std::vector<SoftMeshClusters> soft_mesh_clusters_;

  const eti::airway::AirwayScene& scene_;
  SceneInteractionSettings settings_;
  RigidLayer layer_;
  std::vector<std::int32_t> part_mesh_;  // rigid-layer mesh id per Part (-1 absent)
  std::vector<std::int32_t> scene_mesh_of_layer_mesh_;
  std::vector<Eigen::Vector3d> vertex_scratch_;
  std::vector<std::vector<Eigen::Vector3d>> refitted_vertices_;  // per layer mesh: vertices at its last refit
  std::uint64_t soft_refits_ = 0, soft_updates_ = 0;
  ProbeExtras extras_;
  GumStiffness gum_;
  Eigen::Vector3d gum_force_on_blade_N_ = Eigen::Vector3d::Zero();
  bool gums_in_contact_ = false;
  bool have_previous_tip_ = false;
  Eigen::Vector3d previous_tip_m_ = Eigen::Vector3d::Zero();
  double previous_time_s_ = 0.0;
};
}  // namespace eti::interaction
