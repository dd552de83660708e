#include "eti/interaction/scene_interaction.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "eti/common/error.hpp"
#include "eti/geometry/skinning.hpp"

namespace eti::interaction {
namespace airway = eti::airway;

namespace {
bool blocks_proxy(airway::Part part) {
  return part == airway::Part::skull || part == airway::Part::upper_gums || part == airway::Part::mandible ||
         part == airway::Part::neck;
}

std::vector<InstrumentCapsule> scope_capsules(const airway::AirwayScene& scene) {
  if (!scene.laryngoscope) throw eti::Error("scene interaction: the scene has no laryngoscope");
  std::vector<InstrumentCapsule> capsules;
  for (const airway::PlacedCapsule& placed : scene.laryngoscope->capsules)
    capsules.push_back({placed.local_pose, placed.capsule.radius_m, placed.capsule.half_length_m});
  return capsules;
}

Pose frame_pose(const eti::sim::State& state, const airway::AirwayScene& scene, std::int32_t frame) {
  if (frame >= 0 && static_cast<std::size_t>(frame) < state.frame_poses.size())
    return state.frame_poses[static_cast<std::size_t>(frame)];
  if (frame >= 0 && static_cast<std::size_t>(frame) < scene.rest_frame_poses.size())
    return scene.rest_frame_poses[static_cast<std::size_t>(frame)];
  return Pose::identity();
}

// True when the mesh has never been refitted or a vertex moved more than the tolerance since (squared compare).
bool needs_refit(const std::vector<Eigen::Vector3d>& refitted, const std::vector<Eigen::Vector3d>& current,
                 double tolerance_m) {
  if (refitted.size() != current.size()) return true;
  const double tolerance_sq = tolerance_m * tolerance_m;
  for (std::size_t v = 0; v < current.size(); ++v)
    if ((current[v] - refitted[v]).squaredNorm() > tolerance_sq) return true;
  return tolerance_m == 0.0;
}

OrientedRegion region_of(const airway::OrientedBox& box) { return {box.pose, box.half_extents_m}; }

Pose scope_start(const airway::AirwayScene& scene) {
  const std::int32_t frame = scene.frames.laryngoscope;
  if (frame >= 0 && static_cast<std::size_t>(frame) < scene.model.initial_frame_poses.size())
    return scene.model.initial_frame_poses[static_cast<std::size_t>(frame)];
  return Pose::identity();
}
}  // namespace

Structure structure_of_part(airway::Part part) {
  switch (part) {
    case airway::Part::glottis:
      return Structure::glottis;
    case airway::Part::uvula:
      return Structure::uvula;
    case airway::Part::epiglottis:
      return Structure::epiglottis;
    case airway::Part::esophagus:
      return Structure::esophagus;
    default:
      return Structure::other;
  }
}

SceneInteraction::SceneInteraction(const airway::AirwayScene& scene, const eti::sim::State& state,
                                   const SceneInteractionSettings& settings)
    : scene_(scene),
      settings_(settings),
      layer_(scope_capsules(scene), settings.rigid, scope_start(scene)),
      part_mesh_(static_cast<std::size_t>(airway::kPartCount), -1),
      gum_{eti::schema::tissue_stiffness(scene.description).gum_N_per_m, settings.gum_red_force_N} {
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    const airway::RenderMesh& mesh = scene.meshes[m];
    const MeshRole role = blocks_proxy(mesh.part) ? MeshRole::blocking : MeshRole::sensing;
    std::string name(airway::part_label(mesh.part));
    const std::optional<airway::SweptSpheres> tube =
        settings_.capsule_bones && mesh.rigid_frame >= 0 ? scene.anatomy.swept_spheres(mesh.part) : std::nullopt;
    const std::int32_t id = tube ? layer_.add_static_capsules(tube->polyline_m, tube->radius_m, role, std::move(name),
                                                              static_cast<std::int32_t>(mesh.part))
                                 : layer_.add_static_mesh(mesh.rest_mesh, role, std::move(name));
    part_mesh_[static_cast<std::size_t>(mesh.part)] = id;
    scene_mesh_of_layer_mesh_.push_back(static_cast<std::int32_t>(m));
  }
  refitted_vertices_.resize(scene_mesh_of_layer_mesh_.size());
  soft_mesh_clusters_.resize(scene_mesh_of_layer_mesh_.size());
  for (std::size_t id = 0; id < scene_mesh_of_layer_mesh_.size(); ++id) {
    const airway::RenderMesh& mesh = scene.meshes[static_cast<std::size_t>(scene_mesh_of_layer_mesh_[id])];
    if (mesh.rigid_frame >= 0) continue;
    std::vector<double> reach(scene.model.clusters.size(), -1.0);
    for (std::size_t v = 0; v < mesh.skinning.vertex_count(); ++v)
      for (std::uint32_t e = mesh.skinning.offsets[v]; e < mesh.skinning.offsets[v + 1]; ++e) {
        const auto c = static_cast<std::size_t>(mesh.skinning.clusters[e]);
        reach[c] = std::max(reach[c], (mesh.rest_mesh.vertices[v] - scene.model.clusters.rest_centers_m[c]).norm());
      }
    SoftMeshClusters& followed = soft_mesh_clusters_[id];
    for (std::size_t c = 0; c < reach.size(); ++c)
      if (reach[c] >= 0.0) {
        followed.clusters.push_back(static_cast<std::int32_t>(c));
        followed.reach_m.push_back(reach[c]);
      }
  }
  if (!(settings_.soft_refit_tolerance_m >= 0.0))
    throw eti::Error("scene interaction: the soft-mesh refit tolerance must be >= 0");
  follow_meshes(state);
}

void SceneInteraction::follow_meshes(const eti::sim::State& state) {
  std::vector<Pose> clusters;
  if (settings_.follow_soft_tissue) clusters = airway::cluster_frames(scene_.model, state);
  for (std::size_t id = 0; id < scene_mesh_of_layer_mesh_.size(); ++id) {
    const auto m = static_cast<std::size_t>(scene_mesh_of_layer_mesh_[id]);
    const airway::RenderMesh& mesh = scene_.meshes[m];
    if (mesh.rigid_frame >= 0) {
      const auto f = static_cast<std::size_t>(mesh.rigid_frame);
      const Pose rest = f < scene_.rest_frame_poses.size() ? scene_.rest_frame_poses[f] : Pose::identity();
      layer_.set_static_mesh_pose(static_cast<std::int32_t>(id),
                                  frame_pose(state, scene_, mesh.rigid_frame) * rest.inverse());
    } else if (settings_.follow_soft_tissue) {
      ++soft_updates_;
      if (!may_need_refit(id, clusters)) continue;
      airway::pose_render_mesh(scene_, state, clusters, m, vertex_scratch_);
      std::vector<Eigen::Vector3d>& refitted = refitted_vertices_[id];
      if (!needs_refit(refitted, vertex_scratch_, settings_.soft_refit_tolerance_m)) continue;
      layer_.update_static_mesh_vertices(static_cast<std::int32_t>(id), vertex_scratch_);
      refitted = vertex_scratch_;
      SoftMeshClusters& followed = soft_mesh_clusters_[id];
      followed.frames_at_refit.resize(followed.clusters.size());
      for (std::size_t k = 0; k < followed.clusters.size(); ++k)
        followed.frames_at_refit[k] = clusters[static_cast<std::size_t>(followed.clusters[k])];
      ++soft_refits_;
    }
  }
}

bool SceneInteraction::may_need_refit(std::size_t id, const std::vector<Pose>& clusters) const {
  const SoftMeshClusters& followed = soft_mesh_clusters_[id];
  const double tolerance_m = settings_.soft_refit_tolerance_m;
  if (refitted_vertices_[id].empty() || followed.frames_at_refit.size() != followed.clusters.size() ||
      !(tolerance_m > 0.0))
    return true;
  // The bound against the tolerance less a margin far above the rounding of skinning (1e-12 m on a 10 cm head), so a
  // mesh the bound skips is one whose skinned vertices would all have passed needs_refit's own test.
  const double margin_m = 1e-9;
  for (std::size_t k = 0; k < followed.clusters.size(); ++k) {
    const Pose& now = clusters[static_cast<std::size_t>(followed.clusters[k])];
    const Pose& then = followed.frames_at_refit[k];
    // |R - R'| (operator norm) = 2 sin(theta / 2) <= 4 sin(theta / 4) = 2 |q - q'| (q' signed to the nearer of
    // +-q'): from coordinate differences, free of the cancellation in 1 - cos^2.
    const Eigen::Vector4d q = now.orientation.coeffs(), q_then = then.orientation.coeffs();
    const double rotation_gap = 2.0 * std::min((q - q_then).norm(), (q + q_then).norm());
    if (rotation_gap * followed.reach_m[k] + (now.position - then.position).norm() + margin_m > tolerance_m)
      return true;
  }
  return false;
}

SceneInteractionState SceneInteraction::state() const {
  SceneInteractionState state;
  state.rigid = layer_.state();
  for (const SoftMeshClusters& followed : soft_mesh_clusters_)
    state.soft_mesh_frames_at_refit.push_back(followed.frames_at_refit);
  state.have_previous_tip = have_previous_tip_;
  state.previous_tip_m = previous_tip_m_;
  state.previous_time_s = previous_time_s_;
  return state;
}

void SceneInteraction::restore(const SceneInteractionState& state) {
  if (state.soft_mesh_frames_at_refit.size() != soft_mesh_clusters_.size())
    throw eti::Error(fmt::format("scene interaction: the state has {} collision meshes, the scene {}",
                                 state.soft_mesh_frames_at_refit.size(), soft_mesh_clusters_.size()));
  std::vector<Pose> clusters(scene_.model.clusters.size(), Pose::identity());
  for (std::size_t id = 0; id < soft_mesh_clusters_.size(); ++id) {
    SoftMeshClusters& followed = soft_mesh_clusters_[id];
    const std::vector<Pose>& frames = state.soft_mesh_frames_at_refit[id];
    if (frames.empty()) {
      followed.frames_at_refit.clear();
      refitted_vertices_[id].clear();
      continue;
    }
    if (frames.size() != followed.clusters.size())
      throw eti::Error(fmt::format("scene interaction: collision mesh {} follows {} clusters, the state has {}", id,
                                   followed.clusters.size(), frames.size()));
    for (std::size_t k = 0; k < frames.size(); ++k)
      clusters[static_cast<std::size_t>(followed.clusters[k])] = frames[k];
    const airway::RenderMesh& mesh = scene_.meshes[static_cast<std::size_t>(scene_mesh_of_layer_mesh_[id])];
    refitted_vertices_[id].resize(mesh.rest_mesh.vertices.size());
    eti::geometry::apply_skinning(mesh.skinning, mesh.rest_mesh.vertices, scene_.model.clusters.rest_centers_m,
                                  clusters, refitted_vertices_[id]);
    layer_.update_static_mesh_vertices(static_cast<std::int32_t>(id), refitted_vertices_[id]);
    followed.frames_at_refit = frames;
  }
  layer_.restore(state.rigid);
  have_previous_tip_ = state.have_previous_tip;
  previous_tip_m_ = state.previous_tip_m;
  previous_time_s_ = state.previous_time_s;
}

void SceneInteraction::update(const eti::sim::State& state, const Pose& scope_pose, double dt_s) {
  follow_meshes(state);
  layer_.set_kinematic_target(scope_pose);
  layer_.step(dt_s);
}

std::vector<std::string> SceneInteraction::label_names() {
  std::vector<std::string> names;
  for (int i = 0; i < airway::kPartCount; ++i) names.emplace_back(airway::part_label(static_cast<airway::Part>(i)));
  return names;
}

ProbeFrame measure_state_probes(const airway::AirwayScene& scene, const eti::sim::State& state, const Pose& blade) {
  ProbeFrame frame;
  const airway::LaryngoscopeGeometry& scope = *scene.laryngoscope;
  const airway::Landmarks landmarks = airway::current_landmarks(scene, state);
  const Pose head = frame_pose(state, scene, scene.frames.head);

  frame.blade_tip_position_m = blade.apply(scope.tip_m);
  // The oral axis's sign is a fit's: turned to point from the mouth toward the glottis.
  Eigen::Vector3d into_mouth = landmarks.oral_axis.direction.normalized();
  if (into_mouth.dot(landmarks.glottis_center_m - landmarks.mouth_entry_m) < 0.0) into_mouth = -into_mouth;
  // In the mouth once past the lips; how deep, along the airway: the oral axis alone would stop growing at the
  // posterior pharyngeal wall, where a blade reaching for the glottis turns down.
  const double past_lips_m = insertion_depth_m(frame.blade_tip_position_m, landmarks.mouth_entry_m, into_mouth);
  frame.blade_in_mouth = past_lips_m > 0.0 ? 1 : 0;
  const std::array<Eigen::Vector3d, 5> airway_path = {landmarks.mouth_entry_m, landmarks.uvula_tip_m,
                                                      landmarks.epiglottis_tip_m, landmarks.glottis_center_m,
                                                      landmarks.airway_box.pose.position};
  frame.insertion_depth_m = past_lips_m > 0.0 ? airway_depth_m(frame.blade_tip_position_m, airway_path) : 0.0;
  const BladeAngles angles = blade_angles_in_head(operator_view_of_head(head), blade);
  frame.blade_yaw_rad = angles.yaw_rad;
  frame.blade_pitch_rad = angles.pitch_rad;
  frame.blade_roll_rad = angles.roll_rad;

  // Glottic opening seen from the blade light. Long axis: anterior commissure (top: seen last, when the view is
  // complete) to the midpoint of the vocal processes (bottom: the posterior end, seen first); a vocal process fixes
  // the plane.
  const Pose light = blade * scope.tip_camera;
  GlottisPivots pivots;
  pivots.top_m = landmarks.glottis_points_m[0];
  pivots.side_m = landmarks.glottis_points_m[1];
  pivots.bottom_m = 0.5 * (landmarks.glottis_points_m[1] + landmarks.glottis_points_m[2]);
  frame.glottic_opening_frac =
      glottic_opening_fraction(pivots, light.position, light.rotate(Eigen::Vector3d::UnitX()).normalized());

  if (scene.shapes.blade_capsules.size() >= 3 && scene.bodies.epiglottis.count > 0) {
    const std::int32_t distal = scene.shapes.blade_capsules[2];
    frame.blade_on_epiglottis = shapes_touch_particles(state.contacts, std::span(&distal, 1),
                                                       scene.bodies.epiglottis.first, scene.bodies.epiglottis.count)
                                    ? 1
                                    : 0;
  }

  if (scene.ett && scene.bodies.ett.count > 0) {
    const Eigen::Vector3d tip = airway::ett_tip(scene, state);
    frame.ett_tip_position_m = tip;
    const EttRegions regions{region_of(landmarks.airway_box), region_of(landmarks.esophagus_box)};
    const std::vector<Eigen::Vector3d> tip_point{tip};
    const std::vector<std::int32_t> tip_index{0};
    const EttPlacement placement = ett_placement(regions, tip_point, tip_index);
    frame.ett_in_airway = placement == EttPlacement::airway ? 1 : 0;
    frame.ett_in_esophagus = placement == EttPlacement::esophagus ? 1 : 0;
    frame.ett_in_mouth = insertion_depth_m(tip, landmarks.mouth_entry_m, into_mouth) > 0.0 ? 1 : 0;
  }
  return frame;
}

ProbeFrame SceneInteraction::measure(const eti::sim::State& state) {
  // The blade the user sees is where the PBD layer puts it: the proxy's last non-colliding pose.
  const Pose blade = layer_.last_non_colliding_proxy_pose();
  ProbeFrame frame = measure_state_probes(scene_, state, blade);
  const airway::LaryngoscopeGeometry& scope = *scene_.laryngoscope;

  // Gums: the kinematic blade's penetration where the proxy touches the upper-gum mesh.
  const GumProbe gum = gum_probe(layer_.contacts(), mesh_of_part(airway::Part::upper_gums), layer_.kinematic_pose(),
                                 layer_.proxy_pose(), scope.tip_m, gum_);
  frame.gum_penetration_m = gum.penetration_m;
  frame.gum_force_N = gum.force_N;
  extras_.gum_colour = gum.colour;
  gum_force_on_blade_N_ = gum.force_on_blade_N;
  gums_in_contact_ = gum.contacts > 0;

  // Sight line from the blade light.
  const SightLine line = sight_line(layer_, blade * scope.tip_camera, settings_.sight_line_max_m);
  frame.sightline_hit_m = line.point_m;
  frame.sightline_label = line.hit ? line.label : -1;

  if (scene_.ett && scene_.bodies.ett.count > 0) {
    const Eigen::Vector3d& tip = frame.ett_tip_position_m;
    if (have_previous_tip_ && state.time_s > previous_time_s_)
      frame.ett_tip_velocity_m_per_s = (tip - previous_tip_m_) / (state.time_s - previous_time_s_);
    have_previous_tip_ = true;
    previous_tip_m_ = tip;
    previous_time_s_ = state.time_s;
  }
  measure_extras(state);
  return frame;
}

void SceneInteraction::measure_extras(const eti::sim::State& state) {
  const airway::Landmarks landmarks = airway::current_landmarks(scene_, state);
  const Pose head = frame_pose(state, scene_, scene_.frames.head);
  const Pose initial_head = scene_.frames.head >= 0
                                ? scene_.model.initial_frame_poses[static_cast<std::size_t>(scene_.frames.head)]
                                : Pose::identity();
  extras_.head_angle_rad = head_angle_rad(initial_head, head, Eigen::Vector3d::UnitY());
  extras_.oral_pharyngeal_angle_rad =
      axis_angle_rad(landmarks.oral_axis.direction, landmarks.pharyngeal_axis.direction);
  extras_.pharyngeal_laryngeal_angle_rad =
      axis_angle_rad(landmarks.pharyngeal_axis.direction, landmarks.laryngeal_axis.direction);
}
}  // namespace eti::interaction
