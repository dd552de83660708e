#include "eti/replay/trial_scene.hpp"

#include <fmt/format.h>

#include <cmath>

#include "eti/airway/anatomy.hpp"
#include "eti/airway/instruments.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/schema/scene.hpp"

namespace eti::render {
namespace {
using airway::Part;

struct TissueLook {
  Eigen::Vector3f diffuse;
  Eigen::Vector3f cap;
  float specular;
};

// Per-tissue colours (linear RGB); caps are the flat colour of the cut.
TissueLook tissue_look(Part part) {
  switch (part) {
    case Part::skull:
    case Part::mandible:
    case Part::neck:
      return {{0.85f, 0.82f, 0.72f}, {0.93f, 0.9f, 0.8f}, 0.1f};
    case Part::upper_gums:
      return {{0.75f, 0.35f, 0.4f}, {0.8f, 0.3f, 0.4f}, 0.2f};
    case Part::body_tissue:
      return {{0.8f, 0.55f, 0.48f}, {0.85f, 0.5f, 0.45f}, 0.12f};
    case Part::tongue:
      return {{0.7f, 0.22f, 0.25f}, {0.75f, 0.12f, 0.18f}, 0.25f};
    case Part::epiglottis:
      return {{0.9f, 0.6f, 0.55f}, {0.95f, 0.7f, 0.3f}, 0.25f};
    case Part::vallecula:
      return {{0.7f, 0.4f, 0.4f}, {0.6f, 0.3f, 0.5f}, 0.2f};
    case Part::uvula:
      return {{0.8f, 0.4f, 0.45f}, {0.85f, 0.35f, 0.6f}, 0.25f};
    case Part::glottis:
      return {{0.92f, 0.85f, 0.75f}, {0.95f, 0.95f, 0.6f}, 0.3f};
    case Part::trachea:
      return {{0.75f, 0.55f, 0.55f}, {0.4f, 0.6f, 0.9f}, 0.2f};
    case Part::esophagus:
      return {{0.7f, 0.45f, 0.4f}, {0.5f, 0.75f, 0.45f}, 0.2f};
    case Part::count:
      break;
  }
  return {{0.7f, 0.7f, 0.7f}, {0.7f, 0.7f, 0.7f}, 0.1f};
}

// Enclosing tissue first: a later cap wins on the same pixel.
constexpr Part kDrawOrder[] = {Part::body_tissue, Part::skull,   Part::upper_gums, Part::mandible,
                               Part::neck,        Part::tongue,  Part::epiglottis, Part::vallecula,
                               Part::uvula,       Part::glottis, Part::trachea,    Part::esophagus};

Eigen::Affine3d to_affine(const geometry::Pose& pose) {
  Eigen::Affine3d affine = Eigen::Affine3d::Identity();
  affine.linear() = pose.orientation.toRotationMatrix();
  affine.translation() = pose.position;
  return affine;
}

geometry::Pose rotation_about_y(const Eigen::Vector3d& pivot_m, double angle_rad) {
  geometry::Pose pose;
  pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitY()));
  pose.position = pivot_m - pose.orientation * pivot_m;
  return pose;
}

double value_or_zero(const std::vector<double>& values, size_t frame) {
  return frame < values.size() && std::isfinite(values[frame]) ? values[frame] : 0.0;
}

std::string outcome_message(const std::string& result) {
  if (result == "trachea") return "Outcome: ETT in the trachea";
  if (result == "esophagus") return "Outcome: ETT in the esophagus";
  if (result == "aborted") return "Outcome: attempt aborted";
  if (result.empty() || result == "none") return "";
  return "Outcome: " + result;
}
}  // namespace

struct TrialScene::Impl {
  const LoggedTrial& trial;
  std::optional<airway::Anatomy> anatomy;
  airway::LaryngoscopeGeometry scope = airway::laryngoscope_geometry(airway::BladeSize::miller_1);
  double ett_length_m = 0.12;
  struct PartMesh {
    Part part;
    airway::Carrier carrier;
    MeshHandle mesh;
  };
  std::vector<PartMesh> parts;
  MeshHandle scope_mesh, ett_mesh, suction_mesh;

  // Carrier poses for the logged controls: the table tilts everything about the origin, the head rotates about
  // the neck joint (positive: extension, chin up), the mandible about its hinge (positive: opening).
  geometry::Pose carrier_pose(airway::Carrier carrier, size_t frame) const {
    const geometry::Pose table = rotation_about_y(Eigen::Vector3d::Zero(), value_or_zero(trial.table_angle_rad, frame));
    if (carrier == airway::Carrier::table || !anatomy) return table;
    const geometry::Pose head =
        table * rotation_about_y(anatomy->landmarks.neck_joint_m, value_or_zero(trial.head_angle_rad, frame));
    if (carrier == airway::Carrier::head) return head;
    return head * rotation_about_y(anatomy->landmarks.jaw_hinge_m, -value_or_zero(trial.jaw_angle_rad, frame));
  }

  std::optional<geometry::Pose> instrument_pose(const std::string& name, size_t frame) const {
    const auto found = trial.instruments.find(name);
    if (found == trial.instruments.end() || frame >= found->second.poses.size()) return std::nullopt;
    return found->second.poses[frame];
  }
};

TrialScene::TrialScene(const LoggedTrial& trial, Renderer& renderer, double mesh_cell_m)
    : impl_(std::make_unique<Impl>(Impl{trial, std::nullopt, {}, 0.12, {}, {}, {}, {}})) {
  Impl& impl = *impl_;
  impl.scope = airway::laryngoscope_geometry(airway::BladeSize::miller_1);
  try {
    const schema::SceneDescription scene = schema::parse_scene(trial.scene_text, "the log's scene/text");
    const airway::PatientPreset preset =
        scene.patient_preset == "preterm" ? airway::PatientPreset::preterm : airway::PatientPreset::term;
    impl.anatomy =
        airway::build_anatomy(airway::anatomy_parameters(preset, scene.difficulty.tongue_scale), mesh_cell_m);
    if (scene.laryngoscope)
      impl.scope = airway::laryngoscope_geometry(airway::blade_from_name(scene.laryngoscope->blade));
    if (scene.ett) impl.ett_length_m = airway::ett_geometry(scene.ett->inner_diameter_mm).length_m;
  } catch (const Error& error) {
    anatomy_note_ = fmt::format("anatomy not drawn ({})", error.what());
  }
  if (impl.anatomy)
    for (Part part : kDrawOrder) {
      const airway::AnatomyPart& anatomy_part = impl.anatomy->part(part);
      if (anatomy_part.mesh.triangles.empty()) continue;
      impl.parts.push_back({part, anatomy_part.carrier, renderer.upload(anatomy_part.mesh)});
    }
  geometry::MeshData scope_mesh;
  for (const airway::PlacedCapsule& placed : impl.scope.capsules) {
    geometry::MeshData capsule =
        geometry::make_capsule_mesh(placed.capsule.radius_m, placed.capsule.half_length_m, 16, 4);
    geometry::transform_mesh(capsule, placed.local_pose);
    geometry::append_mesh(scope_mesh, capsule);
  }
  impl.scope_mesh = renderer.upload(scope_mesh);
  geometry::MeshData ett = geometry::make_cylinder_mesh(0.0021, impl.ett_length_m / 2, 16);
  geometry::transform_mesh(ett, geometry::Pose{Eigen::Vector3d(impl.ett_length_m / 2, 0, 0), {}});
  impl.ett_mesh = renderer.upload(ett);
  geometry::MeshData suction = geometry::make_cylinder_mesh(0.0013, 0.1, 12);
  geometry::transform_mesh(suction, geometry::Pose{Eigen::Vector3d(0.1, 0, 0), {}});
  impl.suction_mesh = renderer.upload(suction);
}

TrialScene::~TrialScene() = default;

FrameScene TrialScene::frame_scene(size_t frame) const {
  const Impl& impl = *impl_;
  FrameScene scene;
  for (const Impl::PartMesh& part : impl.parts) {
    const TissueLook look = tissue_look(part.part);
    RenderItem item;
    item.mesh = part.mesh;
    item.world_from_mesh = to_affine(impl.carrier_pose(part.carrier, frame));
    item.material.diffuse_rgb = look.diffuse;
    item.material.specular = look.specular;
    item.cap_rgb = look.cap;
    scene.items.push_back(item);
  }
  if (const auto pose = impl.instrument_pose("laryngoscope", frame)) {
    RenderItem item;
    item.mesh = impl.scope_mesh;
    item.world_from_mesh = to_affine(*pose);
    item.material.diffuse_rgb = Eigen::Vector3f(0.75f, 0.77f, 0.8f);
    item.material.specular = 0.6f;
    item.material.shininess = 48;
    item.cap_rgb = Eigen::Vector3f(0.6f, 0.6f, 0.65f);
    item.in_scope_view = false;
    scene.items.push_back(item);
    scene.scope_tip_camera = *pose * impl.scope.tip_camera;
  }
  for (const auto& [name, mesh, rgb] : {std::tuple{"ett", impl.ett_mesh, Eigen::Vector3f(0.85f, 0.9f, 0.95f)},
                                        std::tuple{"suction", impl.suction_mesh, Eigen::Vector3f(0.9f, 0.9f, 0.6f)}})
    if (const auto pose = impl.instrument_pose(name, frame)) {
      RenderItem item;
      item.mesh = mesh;
      item.world_from_mesh = to_affine(*pose);
      item.material.diffuse_rgb = rgb;
      item.material.specular = 0.5f;
      item.cap_rgb = rgb;
      scene.items.push_back(item);
    }
  return scene;
}

OverlayFrame TrialScene::overlay_frame(size_t frame) const {
  const Impl& impl = *impl_;
  const LoggedTrial& trial = impl.trial;
  OverlayFrame overlay;
  overlay.time_s = trial.time_s.at(frame);
  if (impl.anatomy) {
    const airway::Landmarks& marks = impl.anatomy->landmarks;
    const geometry::Pose head = impl.carrier_pose(airway::Carrier::head, frame);
    const geometry::Pose table = impl.carrier_pose(airway::Carrier::table, frame);
    // The oral axis rides on the head; the pharyngeal and laryngeal axes on the table (airway::current_landmarks).
    overlay.axes = {
        {"oral", head.apply(marks.oral_axis.pivot_m), head.rotate(marks.oral_axis.direction), 0.03},
        {"pharyngeal", table.apply(marks.pharyngeal_axis.pivot_m), table.rotate(marks.pharyngeal_axis.direction),
         0.025},
        {"laryngeal", table.apply(marks.laryngeal_axis.pivot_m), table.rotate(marks.laryngeal_axis.direction), 0.02}};
    overlay.upper_gum_m = head.apply(marks.upper_gum_m);
  }
  if (frame < trial.gum_force_N.size() && std::isfinite(trial.gum_force_N[frame]))
    overlay.gum_force_N = trial.gum_force_N[frame];
  if (frame < trial.sightline_hit_m.size() && trial.sightline_hit_m[frame].allFinite()) {
    overlay.sightline_hit_m = trial.sightline_hit_m[frame];
    const int label = frame < trial.sightline_label.size() ? trial.sightline_label[frame] : -1;
    if (label >= 0 && static_cast<size_t>(label) < trial.labels.size()) overlay.sightline_label = trial.labels[label];
  }
  if (frame < trial.glottic_opening_frac.size() && std::isfinite(trial.glottic_opening_frac[frame]))
    overlay.glottic_opening_frac = trial.glottic_opening_frac[frame];
  const auto scope_pose = impl.instrument_pose("laryngoscope", frame);
  if (scope_pose) overlay.handle_m = scope_pose->apply(Eigen::Vector3d(0, 0, impl.scope.handle_length_m));
  if (trial.outcome_time_s && overlay.time_s + 1e-9 >= *trial.outcome_time_s)
    overlay.outcome_message = outcome_message(trial.outcome);
  // The blade-tip trajectory up to this frame: the logged probe, else the tip carried by the logged pose.
  for (size_t i = 0; i <= frame; ++i) {
    if (!trial.blade_tip_m.empty()) {
      overlay.trajectory_m.push_back(trial.blade_tip_m[i]);
    } else if (const auto pose = impl.instrument_pose("laryngoscope", i)) {
      overlay.trajectory_m.push_back(pose->apply(impl.scope.tip_m));
    }
  }
  return overlay;
}

ViewSettings TrialScene::default_settings() const {
  const Impl& impl = *impl_;
  ViewSettings settings;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  if (impl.anatomy) {
    const airway::Landmarks& marks = impl.anatomy->landmarks;
    centre = 0.5 * (marks.mouth_entry_m + marks.glottis_center_m);
  } else if (const auto found = impl.trial.instruments.find("laryngoscope"); found != impl.trial.instruments.end()) {
    for (const geometry::Pose& pose : found->second.poses) centre += pose.position;
    centre /= static_cast<double>(found->second.poses.size());
  }
  settings.orbit.target_m = centre;
  settings.orbit.azimuth_deg = -60;
  settings.orbit.elevation_deg = 35;
  settings.orbit.distance_m = 0.22;
  settings.section.point_m = Eigen::Vector3d(0, centre.y(), 0);
  settings.section.centre_m = centre;
  settings.section.distance_m = 0.16;
  return settings;
}
}  // namespace eti::render
