// ModelBuilder: validation and compilation of a particle scene into an immutable Model.
#include "eti/sim/builder.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <utility>

#include "colouring.hpp"
#include "eti/common/error.hpp"
#include "solver_parts.hpp"

namespace eti::sim {
namespace {
bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

void check_stiffness(const Stiffness& stiffness, const std::string& what) {
  if (stiffness.kind == Stiffness::Kind::pbd) {
    if (!(stiffness.value >= 0.0 && stiffness.value <= 1.0))
      throw Error(fmt::format("{}: PBD stiffness {} is outside [0, 1]", what, stiffness.value));
  } else if (!(stiffness.value >= 0.0) || !std::isfinite(stiffness.value)) {
    throw Error(fmt::format("{}: XPBD compliance {} must be finite and >= 0", what, stiffness.value));
  }
}

void check_settings(const SolverSettings& s) {
  if (!(s.frame_dt_s > 0.0) || !std::isfinite(s.frame_dt_s))
    throw Error(fmt::format("solver settings: frame_dt_s {} must be finite and > 0", s.frame_dt_s));
  if (s.substeps < 1) throw Error(fmt::format("solver settings: substeps {} must be >= 1", s.substeps));
  if (s.iterations < 1) throw Error(fmt::format("solver settings: iterations {} must be >= 1", s.iterations));
  if (s.fluid_iterations < 0)
    throw Error(fmt::format("solver settings: fluid iterations {} must be >= 0 (0: as many as iterations)",
                            s.fluid_iterations));
  if (!finite(s.gravity_m_per_s2)) throw Error("solver settings: gravity is not finite");
  if (!(s.damping_per_s >= 0.0) || !std::isfinite(s.damping_per_s))
    throw Error(fmt::format("solver settings: damping_per_s {} must be finite and >= 0", s.damping_per_s));
  if (!(s.particle_radius_m >= 0.0) || !std::isfinite(s.particle_radius_m))
    throw Error(fmt::format("solver settings: particle_radius_m {} must be finite and >= 0", s.particle_radius_m));
  if (!(s.particle_collision_margin_m >= 0.0) || !std::isfinite(s.particle_collision_margin_m))
    throw Error("solver settings: particle_collision_margin_m must be finite and >= 0");
  if (!(s.particle_friction >= 0.0) || !std::isfinite(s.particle_friction))
    throw Error("solver settings: particle_friction must be finite and >= 0");
  if (!(s.collision_relaxation > 0.0 && s.collision_relaxation <= 2.0))
    throw Error(fmt::format("solver settings: collision_relaxation {} is outside (0, 2]", s.collision_relaxation));
  if (s.max_shape_contacts_per_particle < 1 || s.max_shape_contacts_per_particle > 255)
    throw Error("solver settings: max_shape_contacts_per_particle must be in [1, 255]");
  if (s.max_particle_neighbours < 1 || s.max_fluid_neighbours < 1)
    throw Error("solver settings: max_particle_neighbours and max_fluid_neighbours must be at least 1");
  if (!(s.max_speed_m_per_s > 0.0)) throw Error("solver settings: max_speed_m_per_s must be > 0");
}

void check_fluid(const FluidSettings& f) {
  if (!(f.rest_density_kg_per_m3 > 0.0) || !std::isfinite(f.rest_density_kg_per_m3))
    throw Error("fluid: rest_density_kg_per_m3 must be finite and > 0");
  if (!(f.kernel_radius_m > 0.0) || !std::isfinite(f.kernel_radius_m))
    throw Error("fluid: kernel_radius_m must be finite and > 0");
  if (!(f.relaxation > 0.0) || !std::isfinite(f.relaxation)) throw Error("fluid: relaxation must be finite and > 0");
  if (!(f.tensile_k >= 0.0) || !(f.tensile_n > 0.0) || !(f.tensile_dq_ratio > 0.0 && f.tensile_dq_ratio < 1.0))
    throw Error("fluid: tensile correction needs k >= 0, n > 0 and 0 < dq_ratio < 1");
  if (!(f.tensile_reference_substep_s > 0.0) || !std::isfinite(f.tensile_reference_substep_s))
    throw Error("fluid: tensile_reference_substep_s must be finite and > 0");
  if (!(f.xsph_viscosity >= 0.0 && f.xsph_viscosity <= 1.0)) throw Error("fluid: xsph_viscosity must be in [0, 1]");
  if (!(f.vorticity_epsilon >= 0.0) || !std::isfinite(f.vorticity_epsilon))
    throw Error("fluid: vorticity_epsilon must be finite and >= 0");
}

}  // namespace

/// Dihedral angle at rest, the same function the solver uses.
static double rest_dihedral(const Model& m, const BendingConstraint& b) {
  const auto& x = m.rest_positions_m;
  return detail::dihedral_angle(x[static_cast<std::size_t>(b.wing_a)], x[static_cast<std::size_t>(b.wing_b)],
                                x[static_cast<std::size_t>(b.edge_a)], x[static_cast<std::size_t>(b.edge_b)]);
}

void ModelBuilder::check_particle(std::int32_t particle, const char* what) const {
  if (particle < 0 || static_cast<std::size_t>(particle) >= model_.rest_positions_m.size())
    throw Error(
        fmt::format("{}: particle {} does not exist ({} particles)", what, particle, model_.rest_positions_m.size()));
}

const Eigen::Vector3d& ModelBuilder::position(std::int32_t particle) const {
  check_particle(particle, "position");
  return model_.rest_positions_m[static_cast<std::size_t>(particle)];
}

std::int32_t ModelBuilder::add_particle(const Eigen::Vector3d& position_m, double mass_kg, const Phase& phase,
                                        const Eigen::Vector3d& velocity_m_per_s) {
  const auto index = static_cast<std::int32_t>(model_.rest_positions_m.size());
  if (!finite(position_m) || !finite(velocity_m_per_s))
    throw Error(fmt::format("particle {}: position or velocity is not finite", index));
  if (!(mass_kg >= 0.0) || !std::isfinite(mass_kg))
    throw Error(fmt::format("particle {}: mass {} kg must be finite and >= 0", index, mass_kg));
  model_.rest_positions_m.push_back(position_m);
  model_.initial_velocities_m_per_s.push_back(velocity_m_per_s);
  model_.masses_kg.push_back(mass_kg);
  model_.inverse_masses_per_kg.push_back(mass_kg > 0.0 ? 1.0 / mass_kg : 0.0);
  model_.phases.push_back(phase);
  return index;
}

void ModelBuilder::pin(std::int32_t particle) {
  check_particle(particle, "pin");
  model_.inverse_masses_per_kg[static_cast<std::size_t>(particle)] = 0.0;
  model_.initial_velocities_m_per_s[static_cast<std::size_t>(particle)].setZero();
}

std::int32_t ModelBuilder::add_distance(std::int32_t a, std::int32_t b, Stiffness stretch) {
  return add_distance(a, b, stretch, stretch);
}

std::int32_t ModelBuilder::add_distance(std::int32_t a, std::int32_t b, Stiffness stretch, Stiffness compress,
                                        double rest_length_m) {
  const auto index = static_cast<std::int32_t>(model_.distances.size());
  const std::string what = fmt::format("distance constraint {}", index);
  check_particle(a, what.c_str());
  check_particle(b, what.c_str());
  if (a == b) throw Error(fmt::format("{}: joins particle {} to itself", what, a));
  check_stiffness(stretch, what);
  check_stiffness(compress, what);
  if (rest_length_m < 0.0) rest_length_m = (position(a) - position(b)).norm();
  if (!std::isfinite(rest_length_m)) throw Error(fmt::format("{}: rest length is not finite", what));
  model_.distances.push_back({a, b, rest_length_m, stretch, compress});
  return index;
}

std::int32_t ModelBuilder::add_bending(std::int32_t wing_a, std::int32_t wing_b, std::int32_t edge_a,
                                       std::int32_t edge_b, Stiffness stiffness) {
  const auto index = static_cast<std::int32_t>(model_.bendings.size());
  const std::string what = fmt::format("bending constraint {}", index);
  for (const std::int32_t p : {wing_a, wing_b, edge_a, edge_b}) check_particle(p, what.c_str());
  std::array<std::int32_t, 4> ids{wing_a, wing_b, edge_a, edge_b};
  std::sort(ids.begin(), ids.end());
  if (std::adjacent_find(ids.begin(), ids.end()) != ids.end())
    throw Error(fmt::format("{}: its four particles must be distinct", what));
  check_stiffness(stiffness, what);
  const Eigen::Vector3d edge = position(edge_b) - position(edge_a);
  const double area_a = edge.cross(position(wing_a) - position(edge_a)).norm();
  const double area_b = edge.cross(position(wing_b) - position(edge_a)).norm();
  if (!(area_a > 1e-12 * edge.squaredNorm()) || !(area_b > 1e-12 * edge.squaredNorm()))
    throw Error(fmt::format("{}: a triangle is degenerate at rest", what));
  BendingConstraint bending{wing_a, wing_b, edge_a, edge_b, 0.0, stiffness};
  bending.rest_angle_rad = rest_dihedral(model_, bending);
  model_.bendings.push_back(bending);
  return index;
}

std::int32_t ModelBuilder::add_particle_attachment(std::int32_t a, std::int32_t b, Stiffness stiffness) {
  const auto index = static_cast<std::int32_t>(model_.particle_attachments.size());
  const std::string what = fmt::format("particle attachment {}", index);
  check_particle(a, what.c_str());
  check_particle(b, what.c_str());
  if (a == b) throw Error(fmt::format("{}: attaches particle {} to itself", what, a));
  check_stiffness(stiffness, what);
  model_.particle_attachments.push_back({a, b, (position(a) - position(b)).norm(), stiffness, stiffness});
  return index;
}

std::int32_t ModelBuilder::add_frame(const Pose& initial_pose) {
  const auto index = static_cast<std::int32_t>(model_.initial_frame_poses.size());
  if (!finite(initial_pose.position) || !initial_pose.orientation.coeffs().allFinite() ||
      std::abs(initial_pose.orientation.norm() - 1.0) > 1e-9)
    throw Error(fmt::format("frame {}: pose must be finite with a unit quaternion", index));
  model_.initial_frame_poses.push_back(initial_pose);
  return index;
}

std::int32_t ModelBuilder::add_frame_attachment(std::int32_t particle, std::int32_t frame, Stiffness stiffness) {
  const auto index = static_cast<std::int32_t>(model_.frame_attachments.size());
  const std::string what = fmt::format("frame attachment {}", index);
  check_particle(particle, what.c_str());
  if (frame < 0 || static_cast<std::size_t>(frame) >= model_.initial_frame_poses.size())
    throw Error(fmt::format("{}: frame {} does not exist", what, frame));
  check_stiffness(stiffness, what);
  const Pose& pose = model_.initial_frame_poses[static_cast<std::size_t>(frame)];
  model_.frame_attachments.push_back({particle, frame, pose.inverse_apply(position(particle)), stiffness});
  return index;
}

void ModelBuilder::bind_to_frame(std::int32_t particle, std::int32_t frame) {
  check_particle(particle, "bind_to_frame");
  if (frame < 0 || static_cast<std::size_t>(frame) >= model_.initial_frame_poses.size())
    throw Error(fmt::format("bind_to_frame: frame {} does not exist", frame));
  for (const KinematicBinding& existing : model_.kinematic_bindings)
    if (existing.particle == particle)
      throw Error(fmt::format("bind_to_frame: particle {} is already kinematic", particle));
  const Pose& pose = model_.initial_frame_poses[static_cast<std::size_t>(frame)];
  model_.kinematic_bindings.push_back({particle, frame, pose.inverse_apply(position(particle))});
  model_.inverse_masses_per_kg[static_cast<std::size_t>(particle)] = 0.0;
}

std::int32_t ModelBuilder::add_cluster(std::span<const std::int32_t> members, double stiffness) {
  const auto index = static_cast<std::int32_t>(cluster_members_.size());
  const std::string what = fmt::format("cluster {}", index);
  if (members.size() < 3) throw Error(fmt::format("{}: needs at least 3 particles, has {}", what, members.size()));
  std::vector<std::int32_t> sorted(members.begin(), members.end());
  for (const std::int32_t p : sorted) check_particle(p, what.c_str());
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
    throw Error(fmt::format("{}: lists a particle twice", what));
  if (!(stiffness >= 0.0 && stiffness <= 1.0))
    throw Error(fmt::format("{}: stiffness {} is outside [0, 1]", what, stiffness));
  cluster_members_.push_back(std::move(sorted));
  cluster_stiffness_.push_back(stiffness);
  cluster_compliance_.push_back(-1.0);
  cluster_mass_weighted_.push_back(0);
  return index;
}

void ModelBuilder::weigh_kinematic_members_by_mass(std::int32_t cluster) {
  if (cluster < 0 || static_cast<std::size_t>(cluster) >= cluster_members_.size())
    throw Error(fmt::format("weigh_kinematic_members_by_mass: no cluster {}", cluster));
  cluster_mass_weighted_[static_cast<std::size_t>(cluster)] = 1;
}

std::int32_t ModelBuilder::add_cluster(std::span<const std::int32_t> members, Stiffness stiffness) {
  if (stiffness.kind == Stiffness::Kind::pbd) return add_cluster(members, stiffness.value);
  check_stiffness(stiffness, fmt::format("cluster {}", cluster_members_.size()));
  const std::int32_t index = add_cluster(members, 1.0);
  cluster_compliance_.back() = stiffness.value;
  return index;
}

std::int32_t ModelBuilder::add_shape(const eti::geometry::ShapeGeometry& geometry, const Pose& local_pose,
                                     const ShapeMaterial& material, std::int32_t frame) {
  const auto index = static_cast<std::int32_t>(model_.shapes.size());
  const std::string what = fmt::format("shape {}", index);
  eti::geometry::validate_shape(geometry);
  if (frame < -1 || frame >= static_cast<std::int32_t>(model_.initial_frame_poses.size()))
    throw Error(fmt::format("{}: frame {} does not exist", what, frame));
  if (!finite(local_pose.position) || std::abs(local_pose.orientation.norm() - 1.0) > 1e-9)
    throw Error(fmt::format("{}: pose must be finite with a unit quaternion", what));
  if (!(material.margin_m >= 0.0) || !std::isfinite(material.margin_m) || !(material.static_friction >= 0.0) ||
      !(material.dynamic_friction >= 0.0) || !std::isfinite(material.static_friction) ||
      !std::isfinite(material.dynamic_friction))
    throw Error(fmt::format("{}: margin and friction coefficients must be finite and >= 0", what));
  model_.shapes.push_back({geometry, local_pose, frame, material});
  return index;
}

std::int32_t ModelBuilder::add_fluid_emitter(const FluidEmitterSpec& spec) {
  const auto index = static_cast<std::int32_t>(model_.emitters.size());
  const std::string what = fmt::format("fluid emitter {}", index);
  if (spec.frame < -1 || spec.frame >= static_cast<std::int32_t>(model_.initial_frame_poses.size()))
    throw Error(fmt::format("{}: frame {} does not exist", what, spec.frame));
  if (!finite(spec.local_point_m) || !finite(spec.local_direction) || !(spec.local_direction.norm() > 1e-12))
    throw Error(fmt::format("{}: point and direction must be finite and the direction non-zero", what));
  if (!(spec.cone_half_angle_rad >= 0.0 && spec.cone_half_angle_rad <= 3.141592653589793))
    throw Error(fmt::format("{}: cone half-angle {} rad is outside [0, pi]", what, spec.cone_half_angle_rad));
  if (!(spec.rate_per_s >= 0.0) || !std::isfinite(spec.rate_per_s))
    throw Error(fmt::format("{}: rate {} per s must be finite and >= 0", what, spec.rate_per_s));
  if (!(spec.min_speed_m_per_s >= 0.0) || !(spec.max_speed_m_per_s >= spec.min_speed_m_per_s) ||
      !std::isfinite(spec.max_speed_m_per_s))
    throw Error(fmt::format("{}: speeds need 0 <= min <= max (finite), got [{}, {}]", what, spec.min_speed_m_per_s,
                            spec.max_speed_m_per_s));
  if (spec.pool_size < 1) throw Error(fmt::format("{}: pool_size {} must be >= 1", what, spec.pool_size));
  if (!(spec.particle_mass_kg > 0.0)) throw Error(fmt::format("{}: particle_mass_kg must be > 0", what));
  if (!(spec.phase.flags & phase_flags::fluid))
    throw Error(fmt::format("{}: its phase must carry phase_flags::fluid", what));
  FluidEmitter emitter;
  emitter.frame = spec.frame;
  emitter.local_point_m = spec.local_point_m;
  emitter.local_direction = spec.local_direction.normalized();
  emitter.cone_half_angle_rad = spec.cone_half_angle_rad;
  emitter.rate_per_s = spec.rate_per_s;
  emitter.min_speed_m_per_s = spec.min_speed_m_per_s;
  emitter.max_speed_m_per_s = spec.max_speed_m_per_s;
  emitter.first_particle = static_cast<std::int32_t>(particle_count());
  emitter.pool_size = spec.pool_size;
  // Parked at the emitter's initial world point (never seen: inactive particles take part in nothing).
  const Eigen::Vector3d park =
      spec.frame < 0 ? spec.local_point_m
                     : model_.initial_frame_poses[static_cast<std::size_t>(spec.frame)].apply(spec.local_point_m);
  for (std::int32_t k = 0; k < spec.pool_size; ++k) add_particle(park, spec.particle_mass_kg, spec.phase);
  model_.emitters.push_back(emitter);
  return index;
}

const FluidEmitter& ModelBuilder::emitter(std::int32_t index) const {
  if (index < 0 || static_cast<std::size_t>(index) >= model_.emitters.size())
    throw Error(fmt::format("emitter {} does not exist", index));
  return model_.emitters[static_cast<std::size_t>(index)];
}

namespace {
/// Emitter pool particles come and go, so nothing may hold them.
void check_pools_unused(const Model& model) {
  if (model.emitters.empty()) return;
  auto check = [&](std::int32_t particle, const char* what, std::size_t index) {
    const std::int32_t e = model.emitter_of_particle[static_cast<std::size_t>(particle)];
    if (e >= 0)
      throw Error(fmt::format("{} {} uses particle {} of fluid emitter {}'s pool (pool particles come and go)", what,
                              index, particle, e));
  };
  for (std::size_t k = 0; k < model.distances.size(); ++k) {
    check(model.distances[k].a, "distance constraint", k);
    check(model.distances[k].b, "distance constraint", k);
  }
  for (std::size_t k = 0; k < model.particle_attachments.size(); ++k) {
    check(model.particle_attachments[k].a, "particle attachment", k);
    check(model.particle_attachments[k].b, "particle attachment", k);
  }
  for (std::size_t k = 0; k < model.bendings.size(); ++k)
    for (const std::int32_t p :
         {model.bendings[k].wing_a, model.bendings[k].wing_b, model.bendings[k].edge_a, model.bendings[k].edge_b})
      check(p, "bending constraint", k);
  for (std::size_t k = 0; k < model.frame_attachments.size(); ++k)
    check(model.frame_attachments[k].particle, "frame attachment", k);
  for (std::size_t k = 0; k < model.kinematic_bindings.size(); ++k)
    check(model.kinematic_bindings[k].particle, "kinematic binding", k);
  for (std::size_t slot = 0; slot < model.clusters.members.size(); ++slot)
    check(model.clusters.members[slot], "cluster", static_cast<std::size_t>(model.clusters.member_clusters[slot]));
  for (std::size_t i = 0; i < model.particle_count(); ++i)
    if (model.emitter_of_particle[i] >= 0 && model.inverse_masses_per_kg[i] == 0.0)
      throw Error(fmt::format("particle {} of fluid emitter {}'s pool is pinned", i, model.emitter_of_particle[i]));
}

/// For a cluster whose kinematic members fix its rotation: when they are all bound to one frame, that frame and the
/// fit of their bound offsets (centre and rotation in the frame's coordinates, see ClusterSet::holding_frames);
/// else -1. The rotation is the polar factor of A = sum_k w_k (l_k - l) (r_k - r)^T by SVD, det-corrected.
std::pair<std::int32_t, Pose> held_cluster_fit(const Model& model, const std::vector<std::int32_t>& members,
                                               const std::vector<std::int32_t>& membership_count,
                                               const std::vector<std::int32_t>& binding_of_particle,
                                               const Eigen::Vector3d& rest_centre,
                                               const Eigen::Vector3d& kinematic_rest_mean) {
  const std::pair<std::int32_t, Pose> not_held{-1, Pose{}};
  std::int32_t frame = -1;
  double total = 0.0;
  Eigen::Vector3d local_centre = Eigen::Vector3d::Zero();
  for (const std::int32_t p : members) {
    const auto i = static_cast<std::size_t>(p);
    if (model.inverse_masses_per_kg[i] != 0.0) continue;
    const std::int32_t binding = binding_of_particle[i];
    if (binding < 0) return not_held;  // pinned in place, not bound: held by nothing that moves it
    const KinematicBinding& bound = model.kinematic_bindings[static_cast<std::size_t>(binding)];
    if (frame >= 0 && bound.frame != frame) return not_held;  // held by two frames (e.g. across the jaw hinge)
    frame = bound.frame;
    const double weight = model.masses_kg[i] / membership_count[i];
    total += weight;
    local_centre += weight * bound.local_offset_m;
  }
  if (frame < 0 || !(total > 0.0)) return not_held;
  local_centre /= total;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  for (const std::int32_t p : members) {
    const auto i = static_cast<std::size_t>(p);
    if (model.inverse_masses_per_kg[i] != 0.0) continue;
    const KinematicBinding& bound = model.kinematic_bindings[static_cast<std::size_t>(binding_of_particle[i])];
    a += (model.masses_kg[i] / membership_count[i]) * (bound.local_offset_m - local_centre) *
         (model.rest_positions_m[i] - rest_centre - kinematic_rest_mean).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  if ((u * svd.matrixV().transpose()).determinant() < 0.0) u.col(2) = -u.col(2);  // smallest singular value's axis
  const Eigen::Matrix3d rotation = u * svd.matrixV().transpose();
  return {frame, Pose{local_centre, Eigen::Quaterniond(rotation).normalized()}};
}

/// ClusterSet::frame_held_rows and the lists it indexes (needs holding_frames, held_fits, stiffness, compliance).
void compile_frame_held_particles(Model& model) {
  ClusterSet& set = model.clusters;
  const std::size_t n = model.particle_count();
  set.frame_held_rows.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const auto begin = static_cast<std::size_t>(set.particle_offsets[i]);
    const auto end = static_cast<std::size_t>(set.particle_offsets[i + 1]);
    if (begin == end || model.inverse_masses_per_kg[i] == 0.0) continue;
    std::int32_t frame = -1;
    bool held = true;
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    double stiffness = 0.0;
    for (std::size_t s = begin; s < end && held; ++s) {
      const auto slot = static_cast<std::size_t>(set.particle_slots[s]);
      const auto c = static_cast<std::size_t>(set.member_clusters[slot]);
      const bool pbd = set.compliance.empty() || set.compliance[c] < 0.0;
      held = pbd && set.holding_frames[c] >= 0 && (frame < 0 || set.holding_frames[c] == frame);
      frame = set.holding_frames[c];
      target +=
          set.stiffness[c] * set.held_fits[c].apply(set.member_rest_offsets_m[slot] - set.kinematic_rest_offsets_m[c]);
      stiffness += set.stiffness[c];
    }
    if (!held) continue;
    set.frame_held_rows[i] = static_cast<std::int32_t>(set.frame_held_frames.size());
    set.frame_held_frames.push_back(frame);
    set.frame_held_targets_m.push_back(target);
    set.frame_held_stiffness.push_back(stiffness);
  }
}

// A cluster's kinematic members (mass-weighted clusters have none): their weighted mean rest offset from the cluster's
// centre and whether they span more than a line (then they fix the cluster's rotation). Appends each member's flag to
// `member_kinematic`.
struct KinematicMembers {
  double total_weight = 0.0;
  Eigen::Vector3d mean_offset_m = Eigen::Vector3d::Zero();
  bool fixes_rotation = false;
};

KinematicMembers kinematic_members(const Model& model, const std::vector<std::int32_t>& cluster_members,
                                   const std::vector<std::int32_t>& membership_count, const Eigen::Vector3d& centre,
                                   bool mass_weighted, std::vector<std::uint8_t>& member_kinematic) {
  KinematicMembers kinematic;
  for (const std::int32_t p : cluster_members) {
    const auto i = static_cast<std::size_t>(p);
    const bool is_kinematic = model.inverse_masses_per_kg[i] == 0.0 && !mass_weighted;
    member_kinematic.push_back(is_kinematic ? 1 : 0);
    if (!is_kinematic) continue;
    const double weight = model.masses_kg[i] / membership_count[i];
    kinematic.total_weight += weight;
    kinematic.mean_offset_m += weight * (model.rest_positions_m[i] - centre);
  }
  if (!(kinematic.total_weight > 0.0)) return kinematic;
  kinematic.mean_offset_m /= kinematic.total_weight;
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (const std::int32_t p : cluster_members) {
    const auto i = static_cast<std::size_t>(p);
    if (model.inverse_masses_per_kg[i] != 0.0) continue;  // (the total is 0 when mass weighted)
    const Eigen::Vector3d offset = model.rest_positions_m[i] - centre - kinematic.mean_offset_m;
    spread += (model.masses_kg[i] / membership_count[i]) * offset * offset.transpose();
  }
  const Eigen::Vector3d values =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(spread, Eigen::EigenvaluesOnly).eigenvalues();
  kinematic.fixes_rotation = values[2] > 0.0 && values[1] > 1e-12 * values[2];
  return kinematic;
}

// Per particle, its slots in ascending cluster order.
void index_particle_slots(ClusterSet& set, std::size_t n) {
  set.particle_offsets.assign(n + 1, 0);
  for (const std::int32_t p : set.members) ++set.particle_offsets[static_cast<std::size_t>(p) + 1];
  for (std::size_t i = 0; i < n; ++i) set.particle_offsets[i + 1] += set.particle_offsets[i];
  set.particle_slots.resize(set.members.size());
  std::vector<std::int32_t> fill(set.particle_offsets.begin(), set.particle_offsets.end() - 1);
  for (std::size_t slot = 0; slot < set.members.size(); ++slot)
    set.particle_slots[static_cast<std::size_t>(fill[static_cast<std::size_t>(set.members[slot])]++)] =
        static_cast<std::int32_t>(slot);
}

void compile_clusters(Model& model, const std::vector<std::vector<std::int32_t>>& members,
                      const std::vector<double>& stiffness, const std::vector<std::uint8_t>& mass_weighted) {
  ClusterSet& set = model.clusters;
  const std::size_t n = model.particle_count();
  std::vector<std::int32_t> membership_count(n, 0);
  for (const auto& list : members)
    for (const std::int32_t p : list) ++membership_count[static_cast<std::size_t>(p)];
  std::vector<std::int32_t> binding_of_particle(n, -1);
  for (std::size_t b = 0; b < model.kinematic_bindings.size(); ++b)
    binding_of_particle[static_cast<std::size_t>(model.kinematic_bindings[b].particle)] = static_cast<std::int32_t>(b);
  for (std::size_t c = 0; c < members.size(); ++c) {
    double total = 0.0;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const std::int32_t p : members[c]) {
      const auto i = static_cast<std::size_t>(p);
      const double weight = model.masses_kg[i] / membership_count[i];
      total += weight;
      centre += weight * model.rest_positions_m[i];
    }
    if (!(total > 0.0)) throw Error(fmt::format("cluster {}: its particles have no mass", c));
    centre /= total;
    Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
    for (const std::int32_t p : members[c]) {
      const auto i = static_cast<std::size_t>(p);
      const double weight = model.masses_kg[i] / membership_count[i];
      const Eigen::Vector3d offset = model.rest_positions_m[i] - centre;
      spread += weight * offset * offset.transpose();
      set.members.push_back(p);
      set.member_clusters.push_back(static_cast<std::int32_t>(c));
      set.member_weights.push_back(weight);
      set.member_rest_offsets_m.push_back(offset);
    }
    const KinematicMembers kinematic =
        kinematic_members(model, members[c], membership_count, centre, mass_weighted[c] != 0, set.member_kinematic);
    const double kinematic_total = kinematic.total_weight;
    const Eigen::Vector3d kinematic_mean = kinematic.mean_offset_m;
    const bool kinematic_fixes_rotation = kinematic.fixes_rotation;
    set.kinematic_total_weights.push_back(kinematic_total);
    set.kinematic_rest_offsets_m.push_back(kinematic_mean);
    set.kinematic_fixes_rotation.push_back(kinematic_fixes_rotation ? 1 : 0);
    const auto [holding_frame, held_fit] =
        kinematic_fixes_rotation
            ? held_cluster_fit(model, members[c], membership_count, binding_of_particle, centre, kinematic_mean)
            : std::pair<std::int32_t, Pose>{-1, Pose::identity()};
    set.holding_frames.push_back(holding_frame);
    set.held_fits.push_back(held_fit);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(spread, Eigen::EigenvaluesOnly);
    const Eigen::Vector3d values = eigen.eigenvalues();  // ascending
    if (!(values[1] > 1e-12 * values[2]))
      throw Error(fmt::format("cluster {}: its rest particles are collinear (shape matching is undefined)", c));
    set.volumetric.push_back(values[0] > 1e-6 * values[2] ? 1 : 0);
    set.offsets.push_back(static_cast<std::int32_t>(set.members.size()));
    set.stiffness.push_back(stiffness[c]);
    set.rest_centers_m.push_back(centre);
    set.total_weights.push_back(total);
    set.rest_spreads.push_back(spread.trace());
  }
  index_particle_slots(set, n);
}

/// The collision classes and which pairs of them can touch; see Model::CollisionClasses. Conservative: the solver
/// still filters each particle pair. O(particles + groups log groups): a million one-particle groups make one class.
Model::CollisionClasses collision_classes(const Model& model) {
  Model::CollisionClasses classes;
  if (!model.particle_collisions) return classes;
  struct GroupInfo {
    std::size_t count = 0;
    bool any_solid = false;    // a particle without the fluid flag
    bool any_dynamic = false;  // a particle with nonzero inverse mass
    bool self_collide = false;
    std::uint32_t channels = 0;
    std::int32_t class_index = -1;
  };
  std::map<std::int32_t, GroupInfo> groups;
  for (std::size_t i = 0; i < model.particle_count(); ++i) {
    const Phase& phase = model.phases[i];
    if (phase.channels == 0) continue;
    GroupInfo& info = groups[phase.group];
    ++info.count;
    info.any_solid = info.any_solid || !(phase.flags & phase_flags::fluid);
    info.any_dynamic = info.any_dynamic || model.inverse_masses_per_kg[i] > 0.0;
    info.self_collide = info.self_collide || (phase.flags & phase_flags::self_collide);
    info.channels |= phase.channels;
  }
  struct ClassInfo {
    GroupInfo behaviour;
    bool touches_itself = false;
  };
  std::vector<ClassInfo> infos;
  std::map<std::tuple<std::uint32_t, bool, bool, bool>, std::int32_t> class_of_behaviour;
  for (auto& [group, info] : groups) {
    const auto key = std::make_tuple(info.channels, info.any_solid, info.any_dynamic, info.self_collide);
    const auto [found, added] = class_of_behaviour.emplace(key, classes.count);
    info.class_index = found->second;
    if (added) {
      ++classes.count;
      classes.group_of_class.push_back(group);
      infos.push_back({info, info.self_collide && info.count >= 2});
    } else {
      infos[static_cast<std::size_t>(info.class_index)].touches_itself = true;  // two groups: they collide
    }
  }
  for (std::size_t a = 0; a < infos.size(); ++a) {
    for (std::size_t b = 0; b < infos.size(); ++b) {
      const GroupInfo& x = infos[a].behaviour;
      const GroupInfo& y = infos[b].behaviour;
      bool possible = (x.channels & y.channels) != 0 && (x.any_solid || y.any_solid) &&
                      (x.any_dynamic || y.any_dynamic);  // fluid-fluid pairs go through the density constraint
      if (a == b) possible = possible && infos[a].touches_itself;
      if (possible) classes.partners.push_back(static_cast<std::int32_t>(b));
    }
    classes.partner_offsets.push_back(static_cast<std::int32_t>(classes.partners.size()));
  }
  classes.class_of_particle.assign(model.particle_count(), -1);
  for (std::size_t i = 0; i < model.particle_count(); ++i)
    if (model.phases[i].channels != 0) classes.class_of_particle[i] = groups.at(model.phases[i].group).class_index;
  return classes;
}

/// Whether any two particles could ever collide (so that a scene without collisions builds no hash).
bool any_collision_pair(const Model& model) {
  if (!(model.settings.particle_radius_m > 0.0)) return false;
  struct GroupInfo {
    std::size_t solid_count = 0;
    std::size_t count = 0;
    bool self_collide = false;
    std::uint32_t channels = 0;
  };
  std::map<std::int32_t, GroupInfo> groups;
  for (const Phase& phase : model.phases) {
    if (phase.channels == 0) continue;
    GroupInfo& info = groups[phase.group];
    ++info.count;
    if (!(phase.flags & phase_flags::fluid)) ++info.solid_count;
    info.self_collide = info.self_collide || (phase.flags & phase_flags::self_collide);
    info.channels |= phase.channels;
  }
  for (const auto& [group, info] : groups)
    if (info.self_collide && info.count >= 2 && info.solid_count >= 1) return true;
  for (auto a = groups.begin(); a != groups.end(); ++a)
    for (auto b = std::next(a); b != groups.end(); ++b)
      if ((a->second.channels & b->second.channels) != 0 && (a->second.solid_count + b->second.solid_count) > 0)
        return true;
  return false;
}
}  // namespace

Model ModelBuilder::build() const {
  Model model = model_;
  check_settings(model.settings);
  const std::size_t n = model.particle_count();

  // Fluid particles: dynamic, one mass, and a fluid material declared.
  for (std::size_t i = 0; i < n; ++i)
    if (model.phases[i].flags & phase_flags::fluid) model.fluid_particles.push_back(static_cast<std::int32_t>(i));
  if (!model.fluid_particles.empty()) {
    if (!model.fluid) throw Error("particles are flagged fluid but no fluid settings were given (set_fluid)");
    check_fluid(*model.fluid);
    const double mass = model.masses_kg[static_cast<std::size_t>(model.fluid_particles.front())];
    for (const std::int32_t p : model.fluid_particles) {
      const auto i = static_cast<std::size_t>(p);
      if (model.inverse_masses_per_kg[i] == 0.0)
        throw Error(fmt::format("fluid particle {} is pinned or kinematic; fluid particles must be dynamic", p));
      if (std::abs(model.masses_kg[i] - mass) > 1e-12 * mass)
        throw Error(fmt::format("fluid particle {} has mass {} kg, others {} kg; one fluid has one particle mass", p,
                                model.masses_kg[i], mass));
    }
    model.fluid_gradient_scale = detail::lattice_gradient_scale(*model.fluid, mass);
  } else {
    model.fluid.reset();  // declared but unused: costs nothing
  }

  for (const DistanceConstraint& d : model.distances)
    if (d.rest_length_m < 0.0) throw Error("distance constraint with negative rest length");

  compile_clusters(model, cluster_members_, cluster_stiffness_, cluster_mass_weighted_);
  if (std::any_of(cluster_compliance_.begin(), cluster_compliance_.end(), [](double c) { return c >= 0.0; }))
    model.clusters.compliance = cluster_compliance_;
  compile_frame_held_particles(model);
  if (!model.emitters.empty()) {
    model.emitter_of_particle.assign(n, -1);
    for (std::size_t e = 0; e < model.emitters.size(); ++e)
      for (std::int32_t k = 0; k < model.emitters[e].pool_size; ++k)
        model.emitter_of_particle[static_cast<std::size_t>(model.emitters[e].first_particle + k)] =
            static_cast<std::int32_t>(e);
    check_pools_unused(model);
  }
  model.particle_collisions = any_collision_pair(model);
  model.collision_classes = collision_classes(model);

  const auto& w = model.inverse_masses_per_kg;
  model.distance_colouring = detail::colour_constraints(model.distances.size(), n, w, [&](std::size_t c) {
    return std::array<std::int32_t, 4>{model.distances[c].a, model.distances[c].b, -1, -1};
  });
  model.attachment_colouring = detail::colour_constraints(model.particle_attachments.size(), n, w, [&](std::size_t c) {
    return std::array<std::int32_t, 4>{model.particle_attachments[c].a, model.particle_attachments[c].b, -1, -1};
  });
  model.bending_colouring = detail::colour_constraints(model.bendings.size(), n, w, [&](std::size_t c) {
    const BendingConstraint& b = model.bendings[c];
    return std::array<std::int32_t, 4>{b.wing_a, b.wing_b, b.edge_a, b.edge_b};
  });
  model.frame_attachment_colouring =
      detail::colour_constraints(model.frame_attachments.size(), n, w, [&](std::size_t c) {
        return std::array<std::int32_t, 4>{model.frame_attachments[c].particle, -1, -1, -1};
      });
  return model;
}
}  // namespace eti::sim
