#pragma once
// The compiled, immutable description of a particle scene: particles' rest data, masses and phases, constraints,
// clusters, kinematic frames, collision shapes, fluid material and solver settings. Build one with ModelBuilder
// (builder.hpp); everything that changes while the scene runs lives in State (state.hpp).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "eti/geometry/pose.hpp"
#include "eti/geometry/shapes.hpp"

namespace eti::sim {
using Pose = eti::geometry::Pose;

/// How hard a constraint is enforced. `pbd`: the seed's stiffness k in [0, 1], which scales every projection (so the
/// effective stiffness depends on iterations and time step). `xpbd`: compliance alpha >= 0 (inverse stiffness, in the
/// constraint's units: m/N for distances, rad/(N m) for bending angles); 0 is rigid. XPBD is independent of the
/// iteration count and of the time step, and its multiplier divided by h^2 is the constraint force.
struct Stiffness {
  enum class Kind : std::uint8_t { pbd, xpbd };
  Kind kind = Kind::pbd;
  double value = 1.0;

  static Stiffness pbd(double k) { return {Kind::pbd, k}; }
  static Stiffness xpbd(double compliance) { return {Kind::xpbd, compliance}; }
  static Stiffness rigid() { return {Kind::xpbd, 0.0}; }
};

/// Particle phase: which object (group) a particle belongs to and how it collides (seed 4.2).
namespace phase_flags {
inline constexpr std::uint8_t self_collide = 1;  // collide with particles of the same group
inline constexpr std::uint8_t fluid = 2;         // carries a PBF density constraint
}  // namespace phase_flags
inline constexpr std::uint32_t all_channels = 0xffffffffu;

struct Phase {
  std::int32_t group = 0;
  std::uint8_t flags = 0;
  /// Particles collide with particles or shapes only when their channel masks share a bit; 0 collides with nothing.
  std::uint32_t channels = all_channels;
};

/// |p_a - p_b| - rest_length; stretch applies when longer than rest, compress when shorter.
struct DistanceConstraint {
  std::int32_t a = -1;
  std::int32_t b = -1;
  double rest_length_m = 0.0;
  Stiffness stretch;
  Stiffness compress;
};

/// Dihedral angle between triangles (wing_a, edge_a, edge_b) and (wing_b, edge_b, edge_a) about the shared edge,
/// minus the rest angle (0 for a flat sheet). Independent of edge lengths (seed eq. 4.16).
struct BendingConstraint {
  std::int32_t wing_a = -1;
  std::int32_t wing_b = -1;
  std::int32_t edge_a = -1;
  std::int32_t edge_b = -1;
  double rest_angle_rad = 0.0;
  Stiffness stiffness;
};

/// Particle held at a point fixed in a kinematic frame: |p - frame(local_offset)| (rest length 0).
struct FrameAttachment {
  std::int32_t particle = -1;
  std::int32_t frame = -1;
  Eigen::Vector3d local_offset_m = Eigen::Vector3d::Zero();
  Stiffness stiffness;
};

/// A kinematic particle (zero inverse mass) whose position is set from a frame each substep.
struct KinematicBinding {
  std::int32_t particle = -1;
  std::int32_t frame = -1;
  Eigen::Vector3d local_offset_m = Eigen::Vector3d::Zero();
};

/// Shape-matching clusters (seed 4.5.3-4.5.4) in compressed rows: cluster c owns members [offsets[c], offsets[c+1]).
/// Goals of overlapping clusters are blended per particle (seed eq. 4.21). A single cluster with stiffness 1 is a
/// rigid body.
struct ClusterSet {
  std::vector<std::int32_t> offsets{0};
  std::vector<std::int32_t> members;                   // particle indices
  std::vector<std::int32_t> member_clusters;           // the cluster of each membership slot
  std::vector<double> member_weights;                  // m_i / (number of clusters holding particle i)
  std::vector<Eigen::Vector3d> member_rest_offsets_m;  // rest position minus the cluster's weighted rest centre
  std::vector<double> stiffness;                       // alpha in [0, 1] per cluster (PBD clusters)
  /// Per cluster: XPBD compliance (m/N) of its members' goal springs, or -1 for a PBD cluster (alpha above). Empty
  /// when no cluster uses compliance.
  std::vector<double> compliance;
  std::vector<Eigen::Vector3d> rest_centers_m;
  std::vector<double> total_weights;
  // sum of w |r|^2 over the members (kg m^2): the size of the fit matrix A of the cluster at rest, against which a
  // collapse to a point is judged
  std::vector<double> rest_spreads;
  std::vector<std::uint8_t> volumetric;  // rest shape spans 3D (inversion is detectable)
  // Per particle, the membership slots that hold its goals: slots [particle_offsets[i], particle_offsets[i+1]).
  std::vector<std::int32_t> particle_offsets;
  std::vector<std::int32_t> particle_slots;
  /// Kinematic members (zero inverse mass: pinned or bound to a frame) weigh infinitely in the fit: a cluster with
  /// any takes its centre from them alone, and its rotation from them alone when their rest offsets are not
  /// collinear (else from all members about their centre, the kinematic ones 1e6 times heavier). Per slot: 1 for a
  /// kinematic member. Per cluster: the kinematic members' summed weight (0: none, the plain mass-weighted fit),
  /// their weighted mean rest offset, and whether they fix the rotation by themselves.
  std::vector<std::uint8_t> member_kinematic;
  std::vector<double> kinematic_total_weights;
  std::vector<Eigen::Vector3d> kinematic_rest_offsets_m;
  std::vector<std::uint8_t> kinematic_fixes_rotation;
  /// Per cluster: the kinematic frame that all its kinematic members are bound to when they fix its rotation (the
  /// ETI tissue's clusters held by one bone), else -1. Such a fit is the frame's pose composed with `held_fits[c]`,
  /// the fit of the members' bound offsets computed once at build: the same centre and rotation as fitting the
  /// members where the frame put them (up to rounding), without the sums, and the same within a substep's iterations.
  std::vector<std::int32_t> holding_frames;
  std::vector<Pose> held_fits;
  /// Particles that can move whose clusters are all PBD clusters held by one frame (tissue beside a bone): the blend
  /// of their goals is frame.rotation * target + stiffness * frame.position, with target = sum_c alpha_c (the goal of
  /// cluster c in the frame's coordinates) and stiffness = sum_c alpha_c, so one transform stands in for a goal per
  /// cluster. Per particle index: its row in the lists below, or -1.
  std::vector<std::int32_t> frame_held_rows;
  std::vector<std::int32_t> frame_held_frames;
  std::vector<Eigen::Vector3d> frame_held_targets_m;
  std::vector<double> frame_held_stiffness;

  std::size_t size() const { return stiffness.size(); }
  bool empty() const { return stiffness.empty(); }
};

/// Collision material of a shape; a particle touches it when their channel masks share a bit.
struct ShapeMaterial {
  double margin_m = 0.0;  // contacts are made this far beyond touching (speculative), so fast particles do not tunnel
  double static_friction = 0.0;
  double dynamic_friction = 0.0;
  std::uint32_t channels = all_channels;
  // Swept contacts: a particle moving farther than its radius relative to the shape within a substep is also tested
  // along its path, so it cannot jump a thin shape (or a shape jump over it). Off for a shape whose pose jumps for
  // reasons that should not carry particles along (see the ETI scene's blade).
  bool swept = true;
};

/// A collision shape placed in the world by `local_pose` relative to a kinematic frame (frame -1: the world, static).
struct Shape {
  eti::geometry::ShapeGeometry geometry;
  Pose local_pose;
  std::int32_t frame = -1;
  ShapeMaterial material;
};

/// Position-based fluids (Macklin & Mueller 2013) for particles flagged phase_flags::fluid, with the seed's unilateral
/// density constraint rho_i / rho_0 - 1 <= 0 (eq. 4.22): only compression is resisted, so free surfaces stay loose.
struct FluidSettings {
  double rest_density_kg_per_m3 = 1000.0;
  double kernel_radius_m = 0.0;  // smoothing length h of the poly6 / spiky kernels
  // The two below are relative to the gradient scale G = sum_j |grad_j C_i|^2 of a particle inside a cubic lattice at
  // the rest spacing (m / rho_0)^(1/3), so they mean the same at any particle size.
  double relaxation = 0.01;  // CFM epsilon = relaxation * G
  double tensile_k = 0.1;    // artificial pressure s_corr = -(k / G) (W(r) / W(dq))^n: a density error per pair
  double tensile_n = 4.0;
  /// s_corr is a push applied in every fluid iteration of every substep, so unscaled it acted more often the finer
  /// the step, the way no force does: the column expanded and the dam-break front ran ahead as substeps grew. It is
  /// therefore divided by the fluid iterations and, for substeps shorter than this one, scaled by (h / h_ref)^2 like
  /// a force's displacement (longer substeps keep k as it is: 4x at 1/240 s made the column explode).
  double tensile_reference_substep_s = 1.0 / 480.0;
  double tensile_dq_ratio = 0.2;   // dq = ratio * h
  double xsph_viscosity = 0.01;    // c in v_i += c sum_j (v_j - v_i) W_ij m/rho_j
  double vorticity_epsilon = 0.0;  // vorticity confinement strength (m/s^2 scale); 0 disables it
};

/// A fluid emitter (e.g. saliva from a gland duct). It owns a fixed pool of `pool_size` fluid particles
/// [first_particle, first_particle + pool_size) reserved when the model is built; they start inactive (parked at their
/// rest position, velocity 0) and cost nothing in collision, fluid or projection until emitted.
///
/// Rounding rule: by the end of substep s of frame n the emitter has requested floor(rate_per_s * t) particles,
/// t = frame_dt_s * (n + (s + 1) / substeps) (so floor(rate_per_s * frame_dt_s * N) after N frames, exactly). Each
/// request takes the lowest-index inactive slot of the pool; with none free it is counted as dropped
/// (EmitterCounters::dropped: pool exhaustion is reported, never silent). An emitted particle starts at the emitter's
/// point (the frame's pose at the start of the substep), moved along its velocity by the fraction of the substep it
/// has already flown (k / count for the k-th of count in one substep, so two never coincide), with a direction drawn
/// uniformly from the cone of half-angle cone_half_angle_rad about `local_direction` and a speed uniform in
/// [min_speed, max_speed]; the draws come from State::rng_state (serial, so bit-identical at any thread count).
/// StepInputs::fluid_removals return particles to their pool (see step.hpp).
struct FluidEmitter {
  std::int32_t frame = -1;  // kinematic frame carrying the emitter; -1: the world
  Eigen::Vector3d local_point_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d local_direction = Eigen::Vector3d::UnitY();  // unit (normalised by the builder)
  double cone_half_angle_rad = 0.0;                            // in [0, pi]
  double rate_per_s = 0.0;
  double min_speed_m_per_s = 0.0;
  double max_speed_m_per_s = 0.0;
  std::int32_t first_particle = -1;
  std::int32_t pool_size = 0;
};

enum class InvertedClusterPolicy : std::uint8_t { fail, recover };

struct SolverSettings {
  double frame_dt_s = 1.0 / 60.0;
  int substeps = 1;
  int iterations = 1;
  /// Iterations of the fluid's density constraint per substep, apart from the solids' (0: `iterations`). The fluid
  /// converges by iterations and the solids by substeps; with more fluid iterations than solid ones the extra
  /// iterations project only the density constraint and the contacts (particle and shape), the solids' constraints
  /// resting. A model without fluid ignores it.
  int fluid_iterations = 0;
  /// The density constraint's iterations per substep: fluid_iterations, or iterations when that is 0.
  int fluid_iteration_count() const { return fluid_iterations > 0 ? fluid_iterations : iterations; }
  Eigen::Vector3d gravity_m_per_s2{0.0, -9.81, 0.0};
  double damping_per_s = 0.0;  // velocities decay as exp(-damping * t)
  /// Collision radius of every particle (seed 3.7: "a single collision radius"); particles touch at 2 radii.
  double particle_radius_m = 0.0;
  double particle_collision_margin_m = 0.0;  // neighbour search reach beyond touching
  double particle_friction = 0.0;            // particle-particle friction coefficient
  double collision_relaxation = 1.0;         // Jacobi averaging factor (omega) for particle contacts
  int max_shape_contacts_per_particle = 4;
  /// Neighbour cap per particle (contact rows, and fluid rows separately): a row keeps the first this many neighbours
  /// it finds (in the search's fixed order) and stops after examining 8x this many candidates, so a pathological
  /// pile-up (e.g. a million particles in one cell) costs linear time instead of quadratic. Rows that hit the cap are
  /// counted in State::neighbour_capped_rows (never silent). Contacts at two radii in a packing touch at most 12, so
  /// the default leaves real scenes untouched.
  int max_particle_neighbours = 96;
  int max_fluid_neighbours = 512;
  /// Speed that declares the state exploding (explicit failure rather than garbage).
  double max_speed_m_per_s = 1000.0;
  InvertedClusterPolicy inverted_clusters = InvertedClusterPolicy::fail;
  /// Cluster rotations by Newton steps (converge in ~2 iterations to the exact polar rotation) instead of the plain
  /// Mueller et al. 2016 iteration, which stops at its 20-iteration cap short of it on long or flat clusters (94 % of
  /// the ETI scene's fits). On by default: with it term-default's constraint phase takes 12.1 ms/frame instead of
  /// 19.2 at one thread, and the scene's tests (the ETT's pushes and sag included) pass unchanged.
  bool exact_cluster_rotation = true;
};

/// The compiled scene. Built only by ModelBuilder::build(), which validates everything and precomputes the solver's
/// data (constraint colourings, cluster rest data); never changes afterwards.
struct Model {
  SolverSettings settings;

  // Particles.
  std::vector<Eigen::Vector3d> rest_positions_m;
  std::vector<Eigen::Vector3d> initial_velocities_m_per_s;
  std::vector<double> masses_kg;              // the declared mass (used for cluster weights even when pinned)
  std::vector<double> inverse_masses_per_kg;  // 0 for pinned and kinematic particles
  std::vector<Phase> phases;

  // Constraints, in the order they were added (their index is what the builder returned).
  std::vector<DistanceConstraint> distances;
  std::vector<DistanceConstraint> particle_attachments;
  std::vector<BendingConstraint> bendings;
  std::vector<FrameAttachment> frame_attachments;
  std::vector<KinematicBinding> kinematic_bindings;
  ClusterSet clusters;

  // Kinematic frames (driven by StepInputs) and collision shapes.
  std::vector<Pose> initial_frame_poses;
  std::vector<Shape> shapes;

  std::optional<FluidSettings> fluid;
  std::vector<FluidEmitter> emitters;
  /// Per particle, the emitter whose pool holds it, or -1 (empty when the model has no emitters).
  std::vector<std::int32_t> emitter_of_particle;

  /// Solver order for Gauss-Seidel groups: indices into the lists above, grouped by colour so that no two constraints
  /// of one colour move the same particle; colour k is [colour_starts[k], colour_starts[k+1]).
  struct Colouring {
    std::vector<std::int32_t> order;
    std::vector<std::int32_t> colour_starts{0};
  };
  Colouring distance_colouring;
  Colouring attachment_colouring;
  Colouring bending_colouring;
  Colouring frame_attachment_colouring;

  std::vector<std::int32_t> fluid_particles;  // ascending
  double fluid_gradient_scale = 0.0;          // G above (1/m^2), computed when built
  bool particle_collisions = false;           // some pair of particles can collide (radius > 0, channels overlap)

  /// Which objects can touch which, decided once from the phases (channels, self-collision flag, fluid and pinned
  /// particles), so that the neighbour search only looks where a contact is possible (e.g. soft tissue, which does not
  /// self-collide, never searches among its own particles). Groups with particles of nonzero channels are put in
  /// classes by their collision behaviour (channel mask, any solid / any dynamic particle, self-collision flag): a
  /// group with its own behaviour is its own class; groups that behave alike share one (and then the class touches
  /// itself, since different groups collide). Classes are numbered by their lowest group id; a pair is listed when
  /// some particle of one and some of the other can collide (the per-pair filter still applies within it).
  struct CollisionClasses {
    std::int32_t count = 0;
    std::vector<std::int32_t> group_of_class;      // the lowest phase group in each class
    std::vector<std::int32_t> class_of_particle;   // -1: channels 0 (touches no particle); empty without collisions
    std::vector<std::int32_t> partner_offsets{0};  // classes class a can touch: partners[offsets[a] .. offsets[a+1])
    std::vector<std::int32_t> partners;            // ascending within a row; symmetric relation
  };
  CollisionClasses collision_classes;

  std::size_t particle_count() const { return rest_positions_m.size(); }
  double substep_dt_s() const { return settings.frame_dt_s / settings.substeps; }
};
}  // namespace eti::sim
