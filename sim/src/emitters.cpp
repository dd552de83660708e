// Fluid emitters and removal: pool slots become active at the emitter's rate and go back to the pool when a removal
// sphere takes them. Everything here runs serially in particle order, so it is the same at any thread count.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "eti/common/error.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
namespace {
/// splitmix64 on State::rng_state: a uniform double in [0, 1).
double uniform(std::uint64_t& rng_state) {
  std::uint64_t z = (rng_state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

/// A unit vector drawn uniformly from the spherical cap of half-angle `half_angle` about unit `axis`.
Eigen::Vector3d cone_direction(const Eigen::Vector3d& axis, double half_angle, std::uint64_t& rng_state) {
  const double cos_theta = 1.0 - uniform(rng_state) * (1.0 - std::cos(half_angle));
  const double phi = 2.0 * std::numbers::pi * uniform(rng_state);
  const double sin_theta = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
  const Eigen::Vector3d helper = std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = axis.cross(helper).normalized();
  const Eigen::Vector3d v = axis.cross(u);
  return cos_theta * axis + sin_theta * (std::cos(phi) * u + std::sin(phi) * v);
}

void deactivate(const Model& model, State& state, std::size_t i) {
  state.particle_active[i] = 0;
  state.positions_m[i] = model.rest_positions_m[i];  // parked
  state.velocities_m_per_s[i].setZero();
}

/// Which side searches each class pair (see Workspace::partner_searched) and the rows that search.
void plan_contact_search(const Model& model, Workspace& ws) {
  const Model::CollisionClasses& classes = model.collision_classes;
  const auto class_count = static_cast<std::size_t>(classes.count);
  // Fixed by the model: planned once per workspace.
  if (ws.class_searched.size() != class_count || ws.partner_searched.size() != classes.partners.size()) {
    std::vector<std::int64_t> class_sizes(class_count, 0);
    for (const std::int32_t c : classes.class_of_particle)
      if (c >= 0) ++class_sizes[static_cast<std::size_t>(c)];
    ws.partner_searched.assign(classes.partners.size(), 0);
    ws.class_searched.assign(class_count, 0);
    for (std::size_t a = 0; a < class_count; ++a)
      for (auto k = static_cast<std::size_t>(classes.partner_offsets[a]);
           k < static_cast<std::size_t>(classes.partner_offsets[a + 1]); ++k) {
        const auto b = static_cast<std::size_t>(classes.partners[k]);
        const bool searches = a == b || class_sizes[a] < class_sizes[b] || (class_sizes[a] == class_sizes[b] && a < b);
        ws.partner_searched[k] = searches ? 1 : 0;
        if (searches) ws.class_searched[b] = 1;
      }
  }
  std::vector<std::uint8_t> class_searches(class_count, 0);
  for (std::size_t a = 0; a < class_count; ++a)
    for (auto k = static_cast<std::size_t>(classes.partner_offsets[a]);
         k < static_cast<std::size_t>(classes.partner_offsets[a + 1]); ++k)
      if (ws.partner_searched[k]) class_searches[a] = 1;
  ws.search_particles.clear();
  for (std::size_t c = 0; c < class_count; ++c)
    if (class_searches[c])
      ws.search_particles.insert(ws.search_particles.end(), ws.class_members[c].begin(), ws.class_members[c].end());
  std::sort(ws.search_particles.begin(), ws.search_particles.end());
  ws.contact_row_of_particle.assign(model.particle_count(), -1);
  for (std::size_t r = 0; r < ws.colliding_particles.size(); ++r)
    ws.contact_row_of_particle[static_cast<std::size_t>(ws.colliding_particles[r])] = static_cast<std::int32_t>(r);
}
}  // namespace

void refresh_particle_lists(const Model& model, const State& state, Workspace& ws) {
  const std::size_t n = model.particle_count();
  const auto& active = state.particle_active;
  if (model.particle_collisions || model.fluid) {
    // Contact rows only for dynamic particles of a class that can touch some class; pinned and kinematic particles
    // have none of their own but stay in their class's hash, where dynamic neighbours find them.
    const Model::CollisionClasses& classes = model.collision_classes;
    ws.colliding_particles.clear();
    ws.hashed_particles.clear();
    ws.class_members.resize(static_cast<std::size_t>(classes.count));
    ws.class_hashes.resize(static_cast<std::size_t>(classes.count));
    for (auto& members : ws.class_members) members.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (!active[i]) continue;
      const std::int32_t c = classes.class_of_particle.empty() ? -1 : classes.class_of_particle[i];
      const bool collides =
          c >= 0 && classes.partner_offsets[static_cast<std::size_t>(c) + 1] > classes.partner_offsets[c];
      if (collides) {
        ws.class_members[static_cast<std::size_t>(c)].push_back(static_cast<std::int32_t>(i));
        if (model.inverse_masses_per_kg[i] > 0.0) ws.colliding_particles.push_back(static_cast<std::int32_t>(i));
      }
      if (collides || (model.fluid && (model.phases[i].flags & phase_flags::fluid)))
        ws.hashed_particles.push_back(static_cast<std::int32_t>(i));
    }
    ws.touching_rows.clear();  // until the next search
    plan_contact_search(model, ws);
  }
  if (model.fluid) {
    ws.fluid_rows.clear();
    ws.fluid_row_of_particle.assign(n, -1);
    for (const std::int32_t particle : model.fluid_particles) {
      if (!active[static_cast<std::size_t>(particle)]) continue;
      ws.fluid_row_of_particle[static_cast<std::size_t>(particle)] = static_cast<std::int32_t>(ws.fluid_rows.size());
      ws.fluid_rows.push_back(particle);
    }
  }
}

bool remove_fluid(const Model& model, State& state, const std::vector<StepInputs::RemovalSphere>& spheres) {
  for (std::size_t k = 0; k < spheres.size(); ++k)
    if (!spheres[k].centre_m.allFinite() || !(spheres[k].radius_m >= 0.0) || !std::isfinite(spheres[k].radius_m))
      throw Error(
          fmt::format("step inputs: fluid removal sphere {} needs a finite centre and a finite radius >= 0", k));
  if (spheres.empty() || model.fluid_particles.empty()) return false;
  bool changed = false;
  for (const std::int32_t particle : model.fluid_particles) {
    const auto i = static_cast<std::size_t>(particle);
    if (!state.particle_active[i]) continue;
    for (const StepInputs::RemovalSphere& sphere : spheres) {
      if ((state.positions_m[i] - sphere.centre_m).squaredNorm() > sphere.radius_m * sphere.radius_m) continue;
      deactivate(model, state, i);
      ++state.removed_fluid_particles;
      if (!model.emitter_of_particle.empty()) {
        const std::int32_t e = model.emitter_of_particle[i];
        if (e >= 0) {
          EmitterCounters& counters = state.emitter_counters[static_cast<std::size_t>(e)];
          ++counters.removed;
          --counters.active;
        }
      }
      changed = true;
      break;
    }
  }
  return changed;
}

bool emit_fluid(SubstepContext& ctx, int substep) {
  const Model& model = ctx.model;
  State& state = ctx.state;
  bool changed = false;
  // t = frame_dt * (frame + (s + 1) / substeps): exact at the end of a frame, so N frames give floor(rate dt N).
  const double t = model.settings.frame_dt_s *
                   (static_cast<double>(state.frame) + static_cast<double>(substep + 1) / model.settings.substeps);
  for (std::size_t e = 0; e < model.emitters.size(); ++e) {
    const FluidEmitter& emitter = model.emitters[e];
    EmitterCounters& counters = state.emitter_counters[e];
    const auto due = static_cast<std::uint64_t>(std::floor(emitter.rate_per_s * t));
    if (due <= counters.requested) continue;
    const std::uint64_t count = due - counters.requested;
    counters.requested = due;
    const Pose pose =
        emitter.frame < 0 ? Pose::identity() : ctx.ws.substep_begin_frames[static_cast<std::size_t>(emitter.frame)];
    const Eigen::Vector3d point = pose.apply(emitter.local_point_m);
    const Eigen::Vector3d axis = (pose.orientation * emitter.local_direction).normalized();
    auto slot = static_cast<std::size_t>(emitter.first_particle);
    const auto pool_end = slot + static_cast<std::size_t>(emitter.pool_size);
    for (std::uint64_t k = 0; k < count; ++k) {
      while (slot < pool_end && state.particle_active[slot]) ++slot;
      if (slot == pool_end) {
        counters.dropped += count - k;
        break;
      }
      const Eigen::Vector3d direction = cone_direction(axis, emitter.cone_half_angle_rad, state.rng_state);
      const double speed = emitter.min_speed_m_per_s +
                           (emitter.max_speed_m_per_s - emitter.min_speed_m_per_s) * uniform(state.rng_state);
      const Eigen::Vector3d velocity = speed * direction;
      state.particle_active[slot] = 1;
      state.velocities_m_per_s[slot] = velocity;
      // The k-th of `count` left the emitter k / count of a substep ago.
      state.positions_m[slot] = point + (ctx.h * static_cast<double>(k) / static_cast<double>(count)) * velocity;
      ++counters.emitted;
      ++counters.active;
      changed = true;
    }
  }
  return changed;
}
}  // namespace eti::sim::detail
