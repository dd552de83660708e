#pragma once
// The neonatal ETI scene compiled into one particle Model (seed 5.3-5.5): bones as rigid bodies on kinematic frames
// moved by the skeleton; body tissue, tongue and epiglottis as cluster shape-matched soft bodies; the ETT as a
// particle tube; the laryngoscope and suction catheter as kinematic shapes; collision channels per seed 5.5.
//
// Typical use:
//   const auto description = eti::schema::parse_scene(eti::schema::load_scene_text("term-default"), "term");
//   const eti::airway::AirwayScene scene = eti::airway::build_airway_scene(description);
//   eti::sim::State state = eti::sim::initial_state(scene.model);
//   eti::airway::InstrumentPoses tools; tools.laryngoscope = scope_pose;
//   eti::sim::step(scene.model, state, eti::airway::make_step_inputs(scene, controls, tools));
//   for (std::size_t m = 0; m < scene.meshes.size(); ++m) pose_render_mesh(scene, state, m, vertices);
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "eti/airway/anatomy.hpp"
#include "eti/airway/instruments.hpp"
#include "eti/geometry/skinning.hpp"
#include "eti/schema/scene.hpp"
#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"
#include "eti/sim/step.hpp"

namespace eti::airway {

/// Collision channel bits (particles and shapes collide when their masks share a bit; seed 5.5).
namespace channel {
inline constexpr std::uint32_t soft = 1u << 0;         // tissue, tongue, epiglottis: hit by the blade capsules
inline constexpr std::uint32_t ett = 1u << 1;          // ETT: hit by the thickened blade SDF
inline constexpr std::uint32_t body_sdf = 1u << 2;     // tongue, saliva: kept inside the lumen by the body SDF
inline constexpr std::uint32_t particles = 1u << 3;    // particle-particle contacts between bodies
inline constexpr std::uint32_t suction = 1u << 4;      // suction catheter capsule: tissue, tongue, saliva
inline constexpr std::uint32_t lumen_shell = 1u << 5;  // saliva: the shell around the pharynx' lumen (no leaks)
/// ETT: the walls' rigid outer layer (pinned tissue, tissue on bone). The soft layer inside it meets the tube as its
/// own particles, so the tube deforms the tissue and a blade that lifts the tissue opens the tube's way.
inline constexpr std::uint32_t ett_wall = 1u << 6;
}  // namespace channel

/// Particle groups (sim::Phase::group) of the bodies.
enum class Body : std::int32_t { skull = 0, mandible, neck, tissue, tongue, epiglottis, ett, saliva, count };

struct ParticleRange {
  std::int32_t first = 0;
  std::int32_t count = 0;
  std::int32_t end() const { return first + count; }
  bool contains(std::int32_t particle) const { return particle >= first && particle < end(); }
};
struct ClusterRange {
  std::int32_t first = 0;
  std::int32_t count = 0;
};

/// Particles and clusters of every body (empty ranges for bodies the scene does not build).
struct BodyRanges {
  ParticleRange skull, mandible, neck, tissue, tongue, epiglottis, ett, saliva;
  /// Bones are kinematic particles bound to their frames (rigid by construction, so they need no cluster).
  ClusterRange tissue_clusters, tongue_clusters, epiglottis_cluster;
  std::vector<std::int32_t> pinned_tissue;       // tissue particles pinned to bone (kinematic)
  std::vector<std::int32_t> tongue_attachments;  // sim::Model::particle_attachments indices (tongue to mouth floor)
  std::vector<std::int32_t> ett_connector;       // ETT particles bound to the connector frame
  /// Overlapping shape-matching clusters along the ETT (its bending stiffness; the springs alone converge too slowly).
  ClusterRange ett_clusters;
};

/// Kinematic frame indices in the Model (-1: the scene has no such instrument).
struct FrameIndices {
  std::int32_t table = -1;
  std::int32_t head = -1;  // skull and maxilla, upper gums
  std::int32_t mandible = -1;
  std::int32_t laryngoscope = -1;
  std::int32_t ett_connector = -1;
  std::int32_t suction = -1;
  std::int32_t count = 0;
};

/// Collision shape indices in the Model (-1 when absent).
struct ShapeIndices {
  std::vector<std::int32_t> blade_capsules;  // three, on the laryngoscope frame
  std::int32_t blade_ett_sdf = -1;           // thickened blade, ETT only
  std::int32_t body_sdf_head = -1;           // inward-offset tissue SDF on the head frame (oral part)
  std::int32_t body_sdf_neck = -1;           // same on the table frame (pharynx, larynx, trachea, esophagus)
  std::int32_t body_sdf_mandible = -1;       // same on the mandible frame (mouth floor, lower lip)
  std::int32_t suction_capsule = -1;
  /// The ETT's walls: the rigid outer layer of the tissue (where it is pinned) per carrier; the ETT meets the free
  /// tissue inside it through particle contacts (it has no body_sdf channel).
  std::int32_t ett_wall_sdf_head = -1, ett_wall_sdf_neck = -1, ett_wall_sdf_mandible = -1;
  /// Saliva only: a 10 mm shell around the lumen below the oropharynx (table frame), so pooled saliva cannot seep
  /// through the thin coarse-lattice walls of the pharynx and esophagus. -1 without saliva.
  std::int32_t lumen_shell_sdf = -1;
  /// The same shell where the skull is the nearest bone, on the head frame (the table's holds the rest).
  std::int32_t lumen_shell_sdf_head = -1;
};

/// Skeleton and table controls (radians). Head elevation rotates the head about the neck joint (y axis, positive
/// lifts the chin: extension to the sniffing position); jaw opening rotates the mandible about its hinge (positive
/// opens); table angle tilts the whole patient about the table's y axis.
struct Controls {
  double head_elevation_rad = 0.0;
  double jaw_opening_rad = 0.0;
  double table_angle_rad = 0.0;
};
struct ControlRange {
  double min_rad = 0.0;
  double max_rad = 0.0;
  double clamp(double value) const { return value < min_rad ? min_rad : (value > max_rad ? max_rad : value); }
};
/// From the scene's controls, intersected with the joints' physical ranges (neck 30 degrees of vertical movement,
/// mandible hinge 35 degrees, seed 5.4.1; jaw further scaled by difficulty.jaw_opening_scale).
struct ControlLimits {
  ControlRange head_elevation, jaw_opening, table_angle;
};

/// Instrument poses for one frame (world). Absent: the instrument keeps its last pose.
struct InstrumentPoses {
  std::optional<Pose> laryngoscope;
  std::optional<Pose> ett_connector;
  std::optional<Pose> suction;
  bool suction_on = false;  // trigger held (saliva removal within the radius of the tip)
};

/// A render mesh and how its vertices follow the simulation.
struct RenderMesh {
  Part part = Part::body_tissue;
  eti::geometry::MeshData rest_mesh;  // labelled with `part`, rest (world) coordinates
  /// Rigid parts: the frame whose pose (relative to its rest pose) moves every vertex. -1 for skinned parts.
  std::int32_t rigid_frame = -1;
  /// Skinned parts: weights over Model clusters (indices into Model::clusters).
  eti::geometry::SkinningWeights skinning;
};

/// Saliva emission (only when the scene declares difficulty.saliva): the total rate over the glands and the pool
/// budget (emission beyond it is counted as dropped by the engine, never silent).
struct SalivaSettings {
  double rate_per_s = 0.0;
  std::int32_t pool_per_gland = 0;
};

struct AirwayScene {
  eti::schema::SceneDescription description;
  SalivaSettings saliva;
  Anatomy anatomy;
  eti::sim::Model model;
  FrameIndices frames;
  BodyRanges bodies;
  ShapeIndices shapes;
  ControlLimits limits;
  Controls initial_controls;
  std::vector<RenderMesh> meshes;  // one per anatomical part, enum order
  std::optional<LaryngoscopeGeometry> laryngoscope;
  std::optional<EttGeometry> ett;
  std::optional<SuctionGeometry> suction;
  /// Rest poses of the frames (index by FrameIndices); Model::initial_frame_poses holds the initial ones.
  std::vector<Pose> rest_frame_poses;
};

/// How finely to build (never what: the same bodies, constraints and shapes at any setting).
struct SceneBuildOptions {
  /// Lattice spacing of the soft bodies; 0 takes the preset's (ANATOMY.md). Coarser is faster (tests use it).
  double particle_spacing_m = 0.0;
};

/// Builds the scene the description declares (no ETT: no tube particles; no saliva: no fluid). Throws eti::Error
/// for values the scene cannot be built with.
AirwayScene build_airway_scene(const eti::schema::SceneDescription& description, const SceneBuildOptions& options = {});

/// Poses of table, head and mandible for `controls` (clamped to the limits), indexed like Model frames (instrument
/// frames keep `current` when given, else their initial poses).
std::vector<Pose> skeleton_frame_poses(const AirwayScene& scene, const Controls& controls);
Controls clamp_controls(const AirwayScene& scene, const Controls& controls);

/// The StepInputs for one frame: skeleton from `controls` (clamped), instruments from `tools`; frames of absent
/// tool poses keep their pose in `state` (pass the current state).
eti::sim::StepInputs make_step_inputs(const AirwayScene& scene, const eti::sim::State& state, const Controls& controls,
                                      const InstrumentPoses& tools);

/// Current centre and rotation of every cluster (the frames that skinning uses).
std::vector<Pose> cluster_frames(const eti::sim::Model& model, const eti::sim::State& state);
/// Current vertex positions of scene.meshes[mesh] (resized to its vertex count).
void pose_render_mesh(const AirwayScene& scene, const eti::sim::State& state, std::size_t mesh,
                      std::vector<Eigen::Vector3d>& out_vertices);
/// Same with precomputed cluster_frames (call once per frame for all meshes).
void pose_render_mesh(const AirwayScene& scene, const eti::sim::State& state, std::span<const Pose> clusters,
                      std::size_t mesh, std::vector<Eigen::Vector3d>& out_vertices);

/// Landmarks carried by the skeleton to the state's frame poses (mouth, gums, oral axis on the head; glottis,
/// boxes, laryngeal and pharyngeal axes on the table frame).
Landmarks current_landmarks(const AirwayScene& scene, const eti::sim::State& state);

/// ETT tip position (centre of the tube's last ring of particles) in the state; throws eti::Error when the scene has no
/// ETT.
Eigen::Vector3d ett_tip(const AirwayScene& scene, const eti::sim::State& state);
/// Moves the whole ETT rigidly to `connector` (the connector frame's pose in `state` too), at rest: tube particles
/// at their rest shape carried by the pose, velocities zero. For putting the tube in the hand before a trial or a
/// scripted insertion, so the first pose is not a jump the tube's springs would have to absorb. Throws eti::Error when
/// the scene has no ETT or the state is not the scene's.
void place_ett(const AirwayScene& scene, eti::sim::State& state, const Pose& connector);
enum class TubeOutcome { outside, mouth_or_pharynx, airway, esophagus };
/// Where the ETT tip is: inside the airway box, the esophagus box, the lumen elsewhere, or outside the patient.
TubeOutcome ett_outcome(const AirwayScene& scene, const eti::sim::State& state);
const char* outcome_name(TubeOutcome outcome);
}  // namespace eti::airway
