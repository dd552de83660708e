#include "eti/replay/trial_scene.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "eti/airway/anatomy.hpp"
#include "eti/airway/instruments.hpp"
#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/geometry/skinning.hpp"
#include "eti/replay/state_meshes.hpp"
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

// Cells of a coarse grid over points, for nearest-point queries.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& points, double cell_m) : points_(points), cell_m_(cell_m) {
    for (size_t i = 0; i < points.size(); ++i) cells_[key(cell_of(points[i]))].push_back(i);
  }
  // The nearest point to `query` (searches growing shells of cells; falls back to all points).
  size_t nearest(const Eigen::Vector3d& query) const {
    const Eigen::Vector3i centre = cell_of(query);
    size_t best = 0;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (int shell = 1; shell <= 3; ++shell) {
      for (int dx = -shell; dx <= shell; ++dx)
        for (int dy = -shell; dy <= shell; ++dy)
          for (int dz = -shell; dz <= shell; ++dz) {
            const auto found = cells_.find(key(centre + Eigen::Vector3i(dx, dy, dz)));
            if (found == cells_.end()) continue;
            for (size_t i : found->second)
              if (const double d2 = (points_[i] - query).squaredNorm(); d2 < best_d2) {
                best_d2 = d2;
                best = i;
              }
          }
      // Anything nearer than the searched shell's inner radius cannot lie outside it.
      if (best_d2 <= (shell * cell_m_) * (shell * cell_m_)) return best;
    }
    for (size_t i = 0; i < points_.size(); ++i)
      if (const double d2 = (points_[i] - query).squaredNorm(); d2 < best_d2) {
        best_d2 = d2;
        best = i;
      }
    return best;
  }

 private:
  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const { return (p / cell_m_).array().floor().cast<int>(); }
  static std::int64_t key(const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() & 0x1fffff) << 42) | (static_cast<std::int64_t>(c.y() & 0x1fffff) << 21) |
           static_cast<std::int64_t>(c.z() & 0x1fffff);
  }
  const std::vector<Eigen::Vector3d>& points_;
  double cell_m_;
  std::unordered_map<std::int64_t, std::vector<size_t>> cells_;
};

// The scene's skinning of a part's (finer) render mesh carried onto the drawn mesh: each drawn vertex takes the
// weights of the nearest vertex of the scene's mesh (both are the same surface at rest).
geometry::SkinningWeights transfer_skinning(const airway::RenderMesh& source, const geometry::MeshData& target) {
  const PointGrid grid(source.rest_mesh.vertices, 0.002);
  geometry::SkinningWeights weights;
  weights.offsets.push_back(0);
  for (const Eigen::Vector3d& v : target.vertices) {
    const size_t from = grid.nearest(v);
    for (std::uint32_t k = source.skinning.offsets[from]; k < source.skinning.offsets[from + 1]; ++k) {
      weights.clusters.push_back(source.skinning.clusters[k]);
      weights.weights.push_back(source.skinning.weights[k]);
    }
    weights.offsets.push_back(static_cast<std::uint32_t>(weights.clusters.size()));
  }
  return weights;
}

double value_or_zero(const std::vector<double>& values, size_t frame) {
  return frame < values.size() && std::isfinite(values[frame]) ? values[frame] : 0.0;
}

std::string outcome_message(const std::string& result) {
  if (result == "trachea") return "Outcome: ETT in the trachea";
  if (result == "esophagus") return "Outcome: ETT in the esophagus";
  if (result == "aborted") return "Outcome: attempt aborted";
  if (result == "none") return "Outcome: no tube placed";
  if (result.empty()) return "";
  return "Outcome: " + result;
}
}  // namespace

struct TrialScene::Impl {
  const LoggedTrial& trial;
  Renderer& renderer;
  StateSource* states = nullptr;
  std::optional<airway::AirwayScene> scene;
  airway::LaryngoscopeGeometry scope = airway::laryngoscope_geometry(airway::BladeSize::miller_1);
  double ett_length_m = 0.12;
  struct PartMesh {
    Part part;
    std::int32_t frame = -1;            // the Model frame the part rides on (bones: rigidly; soft: at rest)
    geometry::MeshData rest;            // the drawn mesh at rest (world)
    geometry::SkinningWeights weights;  // soft parts with states, over Model clusters
    MeshHandle mesh;
  };
  std::vector<PartMesh> parts;
  MeshHandle scope_mesh, ett_mesh, suction_mesh, ett_tube, saliva_mesh;
  double saliva_radius_m = 0;

  // What one frame put where: the Model's frame poses, and with states the deformed meshes (uploaded).
  mutable std::optional<size_t> cached_frame;
  mutable std::vector<geometry::Pose> frame_poses;
  mutable bool ett_tube_ok = false;
  mutable size_t saliva_active = 0;
  mutable std::vector<Eigen::Vector3d> scratch_vertices;

  bool draws_state() const { return states != nullptr && scene.has_value(); }

  // Moves the frame's meshes into place (once per frame).
  void prepare(size_t frame) const {
    if (cached_frame == frame || !scene) return;
    if (!draws_state()) {
      airway::Controls controls;
      controls.head_elevation_rad = value_or_zero(trial.head_angle_rad, frame);
      controls.jaw_opening_rad = value_or_zero(trial.jaw_angle_rad, frame);
      controls.table_angle_rad = value_or_zero(trial.table_angle_rad, frame);
      frame_poses = airway::skeleton_frame_poses(*scene, controls);
      cached_frame = frame;
      return;
    }
    const sim::State& state = states->state_at(frame);
    if (state.positions_m.size() != scene->model.particle_count() ||
        state.frame_poses.size() != scene->rest_frame_poses.size() ||
        state.cluster_rotations.size() != scene->model.clusters.rest_centers_m.size())
      throw Error(
          fmt::format("replayed state of frame {} does not fit the log's scene ({} particles, {} frames; the "
                      "scene has {} and {})",
                      frame, state.positions_m.size(), state.frame_poses.size(), scene->model.particle_count(),
                      scene->rest_frame_poses.size()));
    frame_poses = state.frame_poses;
    const std::vector<geometry::Pose> clusters = airway::cluster_frames(scene->model, state);
    for (const PartMesh& part : parts) {
      if (part.weights.vertex_count() == 0) continue;
      scratch_vertices.resize(part.rest.vertices.size());
      geometry::apply_skinning(part.weights, part.rest.vertices, scene->model.clusters.rest_centers_m, clusters,
                               scratch_vertices);
      renderer.update(part.mesh, scratch_vertices);
    }
    ett_tube_ok = false;
    if (scene->ett && scene->bodies.ett.count > 0) {
      try {
        renderer.update(ett_tube, ett_tube_mesh(*scene, state).vertices);
        ett_tube_ok = true;
      } catch (const Error&) {
        // A folded centreline (a failed step) has no tube to draw: the tube is left out of this frame.
      }
    }
    if (scene->bodies.saliva.count > 0) {
      const geometry::MeshData spheres = saliva_spheres_mesh(*scene, state, saliva_radius_m, saliva_active);
      if (saliva_active > 0) renderer.update(saliva_mesh, spheres.vertices);
    }
    cached_frame = frame;
  }

  // World pose of a Model frame relative to its rest pose (what carries a rest mesh).
  geometry::Pose frame_motion(std::int32_t frame) const {
    if (frame < 0 || static_cast<size_t>(frame) >= frame_poses.size()) return {};
    return frame_poses[static_cast<size_t>(frame)] * scene->rest_frame_poses[static_cast<size_t>(frame)].inverse();
  }
  std::int32_t carrier_frame(airway::Carrier carrier) const {
    const airway::FrameIndices& frames = scene->frames;
    return carrier == airway::Carrier::head ? frames.head
                                            : (carrier == airway::Carrier::mandible ? frames.mandible : frames.table);
  }
  // Carrier motions for the overlays (the landmarks ride on them).
  geometry::Pose carrier_pose(airway::Carrier carrier, size_t frame) const {
    if (!scene) return {};
    prepare(frame);
    return frame_motion(carrier_frame(carrier));
  }

  std::optional<geometry::Pose> instrument_pose(const std::string& name, size_t frame) const {
    const auto found = trial.instruments.find(name);
    if (found == trial.instruments.end() || frame >= found->second.poses.size()) return std::nullopt;
    return found->second.poses[frame];
  }
};

TrialScene::TrialScene(const LoggedTrial& trial, Renderer& renderer, double mesh_cell_m, StateSource* states)
    : impl_(std::make_unique<Impl>(trial, renderer, states)) {
  Impl& impl = *impl_;
  std::optional<airway::Anatomy> drawn;
  try {
    const schema::SceneDescription description = schema::parse_scene(trial.scene_text, "the log's scene/text");
    impl.scene = airway::build_airway_scene(description);
    if (impl.scene->laryngoscope) impl.scope = *impl.scene->laryngoscope;
    if (impl.scene->ett) impl.ett_length_m = impl.scene->ett->length_m;
    // The drawn mesh is built at the view's cell (the scene's own meshes are finer than a view needs).
    drawn = airway::build_anatomy(impl.scene->anatomy.parameters, mesh_cell_m);
  } catch (const Error& error) {
    impl.scene.reset();
    anatomy_note_ = fmt::format("anatomy not drawn ({})", error.what());
  }
  if (impl.scene) {
    const airway::AirwayScene& scene = *impl.scene;
    for (Part part : kDrawOrder) {
      const airway::AnatomyPart& anatomy_part = drawn->part(part);
      if (anatomy_part.mesh.triangles.empty()) continue;
      const auto source = std::find_if(scene.meshes.begin(), scene.meshes.end(),
                                       [&](const airway::RenderMesh& mesh) { return mesh.part == part; });
      Impl::PartMesh mesh;
      mesh.part = part;
      mesh.rest = anatomy_part.mesh;
      mesh.frame = impl.carrier_frame(anatomy_part.carrier);
      if (source != scene.meshes.end() && source->rigid_frame >= 0) mesh.frame = source->rigid_frame;
      if (impl.draws_state() && source != scene.meshes.end() && source->rigid_frame < 0)
        mesh.weights = transfer_skinning(*source, mesh.rest);
      mesh.mesh = renderer.upload(mesh.rest);
      impl.parts.push_back(std::move(mesh));
    }
    if (impl.draws_state()) {
      const sim::State rest = sim::initial_state(scene.model);
      if (scene.ett && scene.bodies.ett.count > 0) impl.ett_tube = renderer.upload(ett_tube_mesh(scene, rest));
      if (scene.bodies.saliva.count > 0) {
        impl.saliva_radius_m =
            std::max(scene.model.settings.particle_radius_m, 0.0004);  // touching drops look like a film
        size_t active = 0;
        impl.saliva_mesh = renderer.upload(saliva_spheres_mesh(scene, rest, impl.saliva_radius_m, active));
      }
    }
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

bool TrialScene::draws_state() const { return impl_->draws_state(); }

FrameScene TrialScene::frame_scene(size_t frame) const {
  const Impl& impl = *impl_;
  impl.prepare(frame);
  FrameScene scene;
  for (const Impl::PartMesh& part : impl.parts) {
    const TissueLook look = tissue_look(part.part);
    RenderItem item;
    item.mesh = part.mesh;
    // Skinned vertices are already in the world; everything else rides on its frame.
    if (part.weights.vertex_count() == 0) item.world_from_mesh = to_affine(impl.frame_motion(part.frame));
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
  const Eigen::Vector3f ett_rgb(0.85f, 0.9f, 0.95f);
  const bool tube_from_state = impl.draws_state() && impl.scene->ett && impl.scene->bodies.ett.count > 0;
  if (tube_from_state && impl.ett_tube_ok) {
    RenderItem item;
    item.mesh = impl.ett_tube;
    item.material.diffuse_rgb = ett_rgb;
    item.material.specular = 0.5f;
    item.cap_rgb = ett_rgb;
    scene.items.push_back(item);
  }
  for (const auto& [name, mesh, rgb] : {std::tuple{"ett", impl.ett_mesh, ett_rgb},
                                        std::tuple{"suction", impl.suction_mesh, Eigen::Vector3f(0.9f, 0.9f, 0.6f)}}) {
    if (tube_from_state && std::string(name) == "ett") continue;
    if (const auto pose = impl.instrument_pose(name, frame)) {
      RenderItem item;
      item.mesh = mesh;
      item.world_from_mesh = to_affine(*pose);
      item.material.diffuse_rgb = rgb;
      item.material.specular = 0.5f;
      item.cap_rgb = rgb;
      scene.items.push_back(item);
    }
  }
  if (impl.draws_state() && impl.saliva_active > 0) {
    RenderItem item;
    item.mesh = impl.saliva_mesh;
    item.material.diffuse_rgb = Eigen::Vector3f(0.55f, 0.75f, 0.95f);  // watery blue, glossy
    item.material.specular = 0.8f;
    item.material.shininess = 64;
    scene.items.push_back(item);
  }
  return scene;
}

OverlayFrame TrialScene::overlay_frame(size_t frame) const {
  const Impl& impl = *impl_;
  const LoggedTrial& trial = impl.trial;
  OverlayFrame overlay;
  overlay.time_s = trial.time_s.at(frame);
  if (impl.scene) {
    const airway::Landmarks& marks = impl.scene->anatomy.landmarks;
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
  if (impl.scene) {
    const airway::Landmarks& marks = impl.scene->anatomy.landmarks;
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
