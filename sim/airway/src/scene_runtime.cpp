// Driving a built scene: controls to frame poses, step inputs, skinned render meshes, landmarks and the ETT outcome.
#include <Eigen/Geometry>

#include "anatomy_layout.hpp"
#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/skinning.hpp"

namespace eti::airway {
using Eigen::Vector3d;
namespace {
// Saliva sinks at the distal ends of the esophagus and trachea: this many times (lumen radius + wall) around the end.
constexpr double kLumenEndSinkRadiusFactor = 1.5;
}  // namespace

Controls clamp_controls(const AirwayScene& scene, const Controls& controls) {
  Controls out;
  out.head_elevation_rad = scene.limits.head_elevation.clamp(controls.head_elevation_rad);
  out.jaw_opening_rad = scene.limits.jaw_opening.clamp(controls.jaw_opening_rad);
  out.table_angle_rad = scene.limits.table_angle.clamp(controls.table_angle_rad);
  return out;
}

std::vector<Pose> skeleton_frame_poses(const AirwayScene& scene, const Controls& requested) {
  const Controls c = clamp_controls(scene, requested);
  std::vector<Pose> poses = scene.model.initial_frame_poses;
  const auto rotation_about = [](const Vector3d& pivot, double angle_rad) {
    Pose pose;
    pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, Vector3d::UnitY()));
    pose.position = pivot - pose.orientation * pivot;
    return pose;
  };
  const Pose table = rotation_about(Vector3d::Zero(), c.table_angle_rad);
  // Extension lifts the chin: the face's normal (+z) turns toward the top of the head (+x).
  const Pose head = table * rotation_about(scene.anatomy.landmarks.neck_joint_m, c.head_elevation_rad);
  // Opening swings the chin caudally (toward -x) about the hinge.
  const Pose mandible = head * rotation_about(scene.anatomy.landmarks.jaw_hinge_m, -c.jaw_opening_rad);
  poses[static_cast<std::size_t>(scene.frames.table)] = table;
  poses[static_cast<std::size_t>(scene.frames.head)] = head;
  poses[static_cast<std::size_t>(scene.frames.mandible)] = mandible;
  return poses;
}

sim::StepInputs make_step_inputs(const AirwayScene& scene, const sim::State& state, const Controls& controls,
                                 const InstrumentPoses& tools) {
  sim::StepInputs inputs;
  inputs.frame_poses = skeleton_frame_poses(scene, controls);
  if (state.frame_poses.size() != inputs.frame_poses.size())
    throw Error("airway scene: the state does not belong to this scene (frame count differs)");
  const auto set = [&](std::int32_t frame, const std::optional<Pose>& pose) {
    if (frame < 0) return;
    inputs.frame_poses[static_cast<std::size_t>(frame)] =
        pose ? *pose : state.frame_poses[static_cast<std::size_t>(frame)];
  };
  set(scene.frames.laryngoscope, tools.laryngoscope);
  set(scene.frames.ett_connector, tools.ett_connector);
  set(scene.frames.suction, tools.suction);
  if (scene.bodies.saliva.count > 0) {
    // The esophagus and the trachea end in the scene but not in the body: saliva reaching their ends is swallowed
    // (or aspirated) and returns to the pool, instead of running out of the lumen and falling forever.
    const detail::AnatomyLayout& layout = *scene.anatomy.layout;
    const Pose& table = inputs.frame_poses[static_cast<std::size_t>(scene.frames.table)];
    const std::array<std::size_t, 2> tubes{layout.esophagus_tube, layout.trachea_tube};
    for (std::size_t end = 0; end < tubes.size(); ++end) {
      const detail::Tube& lumen = layout.tubes[tubes[end]];
      inputs.fluid_removals.push_back(
          {table.apply(layout.distal_ends_m[end]), kLumenEndSinkRadiusFactor * (lumen.lumen_radius_m + lumen.wall_m)});
    }
  }
  if (tools.suction_on && scene.suction && scene.bodies.saliva.count > 0) {
    const Pose& suction = inputs.frame_poses[static_cast<std::size_t>(scene.frames.suction)];
    inputs.fluid_removals.push_back({suction.apply(scene.suction->tip_m), scene.suction->removal_radius_m});
  }
  return inputs;
}

std::vector<Pose> cluster_frames(const sim::Model& model, const sim::State& state) {
  const sim::ClusterSet& clusters = model.clusters;
  std::vector<Pose> frames(clusters.size());
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    Vector3d centre = Vector3d::Zero();
    double total = 0.0;
    for (auto slot = clusters.offsets[c]; slot < clusters.offsets[c + 1]; ++slot) {
      const double w = clusters.member_weights[static_cast<std::size_t>(slot)];
      centre += w * state.positions_m[static_cast<std::size_t>(clusters.members[static_cast<std::size_t>(slot)])];
      total += w;
    }
    frames[c].position = total > 0.0 ? Vector3d(centre / total) : clusters.rest_centers_m[c];
    frames[c].orientation =
        c < state.cluster_rotations.size() ? state.cluster_rotations[c] : Eigen::Quaterniond::Identity();
  }
  return frames;
}

void pose_render_mesh(const AirwayScene& scene, const sim::State& state, std::span<const Pose> clusters,
                      std::size_t mesh_index, std::vector<Vector3d>& out_vertices) {
  const RenderMesh& mesh = scene.meshes.at(mesh_index);
  const std::vector<Vector3d>& rest = mesh.rest_mesh.vertices;
  out_vertices.resize(rest.size());
  if (mesh.rigid_frame >= 0) {
    const auto f = static_cast<std::size_t>(mesh.rigid_frame);
    const Pose motion = state.frame_poses.at(f) * scene.rest_frame_poses.at(f).inverse();
    for (std::size_t v = 0; v < rest.size(); ++v) out_vertices[v] = motion.apply(rest[v]);
    return;
  }
  geometry::apply_skinning(mesh.skinning, rest, scene.model.clusters.rest_centers_m, clusters, out_vertices);
}

void pose_render_mesh(const AirwayScene& scene, const sim::State& state, std::size_t mesh_index,
                      std::vector<Vector3d>& out_vertices) {
  const std::vector<Pose> clusters = cluster_frames(scene.model, state);
  pose_render_mesh(scene, state, clusters, mesh_index, out_vertices);
}

Landmarks current_landmarks(const AirwayScene& scene, const sim::State& state) {
  Landmarks m = scene.anatomy.landmarks;
  const Pose& head = state.frame_poses.at(static_cast<std::size_t>(scene.frames.head));
  const Pose& table = state.frame_poses.at(static_cast<std::size_t>(scene.frames.table));
  const auto on = [](const Pose& pose, Vector3d& point) { point = pose.apply(point); };
  const auto axis_on = [](const Pose& pose, Axis& axis) {
    axis.pivot_m = pose.apply(axis.pivot_m);
    axis.direction = pose.rotate(axis.direction);
  };
  on(head, m.mouth_entry_m);
  on(head, m.upper_gum_m);
  on(head, m.uvula_tip_m);
  on(head, m.jaw_hinge_m);
  axis_on(head, m.oral_axis);
  for (Vector3d& gland : m.salivary_glands_m) on(head, gland);
  for (Vector3d& point : m.glottis_points_m) on(table, point);
  on(table, m.glottis_center_m);
  on(table, m.epiglottis_tip_m);
  on(table, m.neck_joint_m);
  axis_on(table, m.pharyngeal_axis);
  axis_on(table, m.laryngeal_axis);
  m.airway_box.pose = table * m.airway_box.pose;
  m.esophagus_box.pose = table * m.esophagus_box.pose;
  return m;
}

Vector3d ett_tip(const AirwayScene& scene, const sim::State& state) {
  if (!scene.ett || scene.bodies.ett.count < 3) throw Error("airway scene: the scene has no ETT");
  Vector3d tip = Vector3d::Zero();
  for (std::int32_t i = scene.bodies.ett.end() - 3; i < scene.bodies.ett.end(); ++i)
    tip += state.positions_m.at(static_cast<std::size_t>(i));
  return tip / 3.0;
}

void place_ett(const AirwayScene& scene, sim::State& state, const Pose& connector) {
  if (!scene.ett || scene.bodies.ett.count < 3) throw Error("airway scene: the scene has no ETT");
  const auto frame = static_cast<std::size_t>(scene.frames.ett_connector);
  if (state.positions_m.size() != scene.model.particle_count() || state.frame_poses.size() <= frame)
    throw Error("airway scene: the state does not belong to this scene");
  const Pose rest = scene.rest_frame_poses.at(frame);
  for (std::int32_t i = scene.bodies.ett.first; i < scene.bodies.ett.end(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    state.positions_m[k] = connector.apply(rest.inverse_apply(scene.model.rest_positions_m[k]));
    state.velocities_m_per_s[k].setZero();
  }
  state.frame_poses[frame] = connector;
  // The bending cluster's rotation turns with the tube (it seeds the next fit).
  const auto cluster = static_cast<std::size_t>(scene.bodies.ett_clusters.first);
  if (scene.bodies.ett_clusters.count > 0 && cluster < state.cluster_rotations.size())
    state.cluster_rotations[cluster] = (connector.orientation * rest.orientation.conjugate()).normalized();
}

TubeOutcome ett_outcome(const AirwayScene& scene, const sim::State& state) {
  const Vector3d tip = ett_tip(scene, state);
  const Landmarks m = current_landmarks(scene, state);
  if (m.airway_box.contains(tip)) return TubeOutcome::airway;
  if (m.esophagus_box.contains(tip)) return TubeOutcome::esophagus;
  const Pose& head = state.frame_poses.at(static_cast<std::size_t>(scene.frames.head));
  const Pose& table = state.frame_poses.at(static_cast<std::size_t>(scene.frames.table));
  if (scene.anatomy.lumen_signed_distance(head.inverse_apply(tip)) < 0.0 ||
      scene.anatomy.lumen_signed_distance(table.inverse_apply(tip)) < 0.0)
    return TubeOutcome::mouth_or_pharynx;
  return TubeOutcome::outside;
}

const char* outcome_name(TubeOutcome outcome) {
  switch (outcome) {
    case TubeOutcome::outside:
      return "outside";
    case TubeOutcome::mouth_or_pharynx:
      return "mouth_or_pharynx";
    case TubeOutcome::airway:
      return "airway";
    case TubeOutcome::esophagus:
      return "esophagus";
  }
  return "unknown";
}
}  // namespace eti::airway
