// Particle-particle collisions: neighbour search through the spatial hash, filtered by group, self-collision flag
// and channels, then Jacobi projection of |p_i - p_j| >= 2r with averaging and friction (Macklin et al. 2014).
#include <algorithm>
#include <cmath>

#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
namespace {
bool may_collide(const Model& model, std::int32_t i, std::int32_t j) {
  const Phase& a = model.phases[static_cast<std::size_t>(i)];
  const Phase& b = model.phases[static_cast<std::size_t>(j)];
  if ((a.channels & b.channels) == 0) return false;
  if ((a.flags & phase_flags::fluid) && (b.flags & phase_flags::fluid)) return false;  // the density constraint acts
  if (model.inverse_masses_per_kg[static_cast<std::size_t>(i)] == 0.0 &&
      model.inverse_masses_per_kg[static_cast<std::size_t>(j)] == 0.0)
    return false;
  if (a.group != b.group) return true;
  if (!(a.flags & phase_flags::self_collide)) return false;
  // Within one object, particles that start closer than a contact apart are neighbours by construction.
  const double contact = 2.0 * model.settings.particle_radius_m;
  return (model.rest_positions_m[static_cast<std::size_t>(i)] - model.rest_positions_m[static_cast<std::size_t>(j)])
             .squaredNorm() >= contact * contact;
}
/// The contact rows (one per colliding particle) from the search rows: a particle's own search's neighbours, then,
/// in search-row order, the particles of other classes whose search found it (its class does not search theirs;
/// distance and may_collide are symmetric, so the pairs are those of searching from both sides). At most max_kept
/// per row (the row is then counted capped).
void join_contact_rows(const Model& model, Workspace& ws, std::size_t max_kept) {
  const auto& classes = model.collision_classes.class_of_particle;
  const NeighbourLists& found = ws.search_neighbours;
  NeighbourLists& rows = ws.contact_neighbours;
  const std::size_t row_count = ws.colliding_particles.size();
  ws.own_counts.assign(row_count, 0);
  ws.mirrored_counts.assign(row_count, 0);
  auto mirrored = [&](std::int32_t i, std::int32_t j) {
    return classes[static_cast<std::size_t>(i)] != classes[static_cast<std::size_t>(j)];
  };
  for (std::size_t s = 0; s < ws.search_particles.size(); ++s) {
    const std::int32_t i = ws.search_particles[s];
    const std::int32_t own_row = ws.contact_row_of_particle[static_cast<std::size_t>(i)];
    const auto begin = static_cast<std::size_t>(found.offsets[s]);
    const auto end = static_cast<std::size_t>(found.offsets[s + 1]);
    if (own_row >= 0) ws.own_counts[static_cast<std::size_t>(own_row)] = static_cast<std::int32_t>(end - begin);
    for (std::size_t k = begin; k < end; ++k) {
      const std::int32_t j = found.indices[k];
      const std::int32_t other_row = ws.contact_row_of_particle[static_cast<std::size_t>(j)];
      if (other_row >= 0 && mirrored(i, j)) ++ws.mirrored_counts[static_cast<std::size_t>(other_row)];
    }
  }
  rows.offsets.assign(row_count + 1, 0);
  std::int64_t capped = found.capped_rows;
  for (std::size_t r = 0; r < row_count; ++r) {
    const std::size_t wanted = static_cast<std::size_t>(ws.own_counts[r]) + ws.mirrored_counts[r];
    if (wanted > max_kept) ++capped;
    rows.offsets[r + 1] = rows.offsets[r] + static_cast<std::int32_t>(std::min(wanted, max_kept));
  }
  rows.indices.resize(static_cast<std::size_t>(rows.offsets[row_count]));
  rows.capped_rows = capped;
  ws.row_fill.assign(rows.offsets.begin(), rows.offsets.end() - 1);
  auto append = [&](std::int32_t row, std::int32_t j) {
    const auto r = static_cast<std::size_t>(row);
    if (ws.row_fill[r] < rows.offsets[r + 1]) rows.indices[static_cast<std::size_t>(ws.row_fill[r]++)] = j;
  };
  for (std::size_t s = 0; s < ws.search_particles.size(); ++s) {  // own neighbours first
    const std::int32_t own_row = ws.contact_row_of_particle[static_cast<std::size_t>(ws.search_particles[s])];
    if (own_row < 0) continue;
    for (auto k = static_cast<std::size_t>(found.offsets[s]); k < static_cast<std::size_t>(found.offsets[s + 1]); ++k)
      append(own_row, found.indices[k]);
  }
  for (std::size_t s = 0; s < ws.search_particles.size(); ++s) {  // then the mirrored ones
    const std::int32_t i = ws.search_particles[s];
    for (auto k = static_cast<std::size_t>(found.offsets[s]); k < static_cast<std::size_t>(found.offsets[s + 1]); ++k) {
      const std::int32_t j = found.indices[k];
      const std::int32_t other_row = ws.contact_row_of_particle[static_cast<std::size_t>(j)];
      if (other_row >= 0 && mirrored(i, j)) append(other_row, i);
    }
  }
  ws.touching_rows.clear();
  for (std::size_t r = 0; r < row_count; ++r)
    if (rows.offsets[r + 1] > rows.offsets[r]) ws.touching_rows.push_back(static_cast<std::int32_t>(r));
  ws.deltas.resize(ws.touching_rows.size());
}

/// The searched classes' hashes (cells of the contact reach) and the fluid's own hash over its active particles (with
/// the cell size, and so the row order, it always had). They are independent, and a build's counting sort is serial:
/// with several to build each is made whole by one thread, the largest first (the ETI scene's tissue and tongue
/// hashes side by side). Who builds a hash changes nothing in it.
void build_hashes(SubstepContext& ctx, double contact_cell_m, double fluid_cell_m) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  auto& jobs = ws.hash_builds;
  jobs.clear();
  if (model.particle_collisions)
    for (std::size_t c = 0; c < ws.class_hashes.size(); ++c)
      if (!ws.class_members[c].empty() && ws.class_searched[c])
        jobs.push_back({&ws.class_hashes[c], &ws.class_members[c], contact_cell_m});
  if (model.fluid) jobs.push_back({&ws.hash, &ws.fluid_rows, fluid_cell_m});
  std::stable_sort(jobs.begin(), jobs.end(),
                   [](const auto& a, const auto& b) { return a.members->size() > b.members->size(); });
  std::size_t total = 0;
  for (const auto& job : jobs) total += job.members->size();
  if (jobs.size() > 1 && !ctx.threads.serial(static_cast<std::int64_t>(total))) {
    const Parallelism inside{1, ctx.threads.min_items, ctx.threads.policy};
    parallel_jobs(static_cast<std::int64_t>(jobs.size()), ctx.threads, [&](std::int64_t k) {
      const auto& job = jobs[static_cast<std::size_t>(k)];
      job.hash->build(*job.members, ws.predicted, job.cell_m, inside);
    });
    return;
  }
  for (const auto& job : jobs) job.hash->build(*job.members, ws.predicted, job.cell_m, ctx.threads);
}
}  // namespace

void find_particle_neighbours(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  const auto& p = ws.predicted;
  const double contact_reach = 2.0 * model.settings.particle_radius_m + model.settings.particle_collision_margin_m;
  const double fluid_reach = model.fluid ? model.fluid->kernel_radius_m : 0.0;
  build_hashes(ctx, contact_reach, std::max(contact_reach, fluid_reach));
  if (model.particle_collisions) {
    // One hash per searched collision class; a search row looks only in the classes its own searches (in ascending
    // class order, each in its fixed cell order), then the pairs are joined into the contact rows (join_contact_rows):
    // the same rows at any thread count.
    const Model::CollisionClasses& classes = model.collision_classes;
    const double reach_sq = contact_reach * contact_reach;
    const double inverse_cell = 1.0 / contact_reach;
    const auto max_kept = static_cast<std::size_t>(model.settings.max_particle_neighbours);
    build_neighbour_rows(
        ws.search_particles, ctx.threads, max_kept, ws.search_neighbours, [&](std::int32_t i, RowFill& row) {
          const Eigen::Vector3d& x_i = p[static_cast<std::size_t>(i)];
          const Eigen::Vector3i cell = SpatialHash::cell_at(x_i, inverse_cell);  // once per row
          const auto own = static_cast<std::size_t>(classes.class_of_particle[static_cast<std::size_t>(i)]);
          for (auto k = static_cast<std::size_t>(classes.partner_offsets[own]);
               k < static_cast<std::size_t>(classes.partner_offsets[own + 1]); ++k) {
            const auto partner = static_cast<std::size_t>(classes.partners[k]);
            if (!ws.partner_searched[k] || ws.class_members[partner].empty()) continue;
            const bool finished =
                ws.class_hashes[partner].for_each_near_cell(cell, [&](std::int32_t j, const Eigen::Vector3d& x_j) {
                  if (!row.examine()) return false;
                  if (j != i && (x_i - x_j).squaredNorm() < reach_sq && may_collide(model, i, j)) return row.keep(j);
                  return true;
                });
            if (!finished) break;
          }
        });
    join_contact_rows(model, ws, max_kept);
  }
  if (model.fluid) {
    build_neighbour_lists(ws.hash, ws.fluid_rows, p, fluid_reach, ctx.threads.heavier(kFluidRowWeight),
                          static_cast<std::size_t>(model.settings.max_fluid_neighbours), ws.fluid_neighbours);
    const std::size_t pairs = ws.fluid_neighbours.indices.size();
    ws.fluid_neighbour_rows.resize(pairs);
    ws.fluid_pair_gradients.resize(pairs);
    ws.fluid_pair_tensile.resize(pairs);
    parallel_for(static_cast<std::int64_t>(pairs), ctx.threads, [&](std::int64_t k) {
      ws.fluid_neighbour_rows[static_cast<std::size_t>(k)] =
          ws.fluid_row_of_particle[static_cast<std::size_t>(ws.fluid_neighbours.indices[static_cast<std::size_t>(k)])];
    });
  }
}

void project_particle_contacts(SubstepContext& ctx) {
  const Model& model = ctx.model;
  Workspace& ws = ctx.ws;
  auto& p = ws.predicted;
  const auto& x = ctx.state.positions_m;
  const auto& w = model.inverse_masses_per_kg;
  const double contact = 2.0 * model.settings.particle_radius_m;
  const double friction = model.settings.particle_friction;
  const double omega = model.settings.collision_relaxation;
  // Rows without neighbours would add a zero.
  const auto rows = static_cast<std::int64_t>(ws.touching_rows.size());
  parallel_for(rows, ctx.threads, [&](std::int64_t t) {
    const auto row = static_cast<std::size_t>(ws.touching_rows[static_cast<std::size_t>(t)]);
    const auto i = static_cast<std::size_t>(ws.colliding_particles[row]);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
    if (w[i] > 0.0) {
      for (auto k = static_cast<std::size_t>(ws.contact_neighbours.offsets[row]);
           k < static_cast<std::size_t>(ws.contact_neighbours.offsets[row + 1]); ++k) {
        const auto j = static_cast<std::size_t>(ws.contact_neighbours.indices[k]);
        const Eigen::Vector3d delta = p[i] - p[j];
        const double distance_sq = delta.squaredNorm();
        if (distance_sq >= contact * contact || distance_sq < 1e-24) continue;
        const double distance = std::sqrt(distance_sq);
        const Eigen::Vector3d normal = delta / distance;
        const double penetration = contact - distance;
        const double share = w[i] / (w[i] + w[j]);
        Eigen::Vector3d correction = (share * penetration) * normal;
        if (friction > 0.0) {
          const Eigen::Vector3d relative = (p[i] - x[i]) - (p[j] - x[j]);
          const Eigen::Vector3d tangential = relative - relative.dot(normal) * normal;
          const double slip = tangential.norm();
          if (slip > 0.0) correction -= share * std::min(friction * penetration / slip, 1.0) * tangential;
        }
        sum += correction;
        ++count;
      }
    }
    ws.deltas[static_cast<std::size_t>(t)] =
        count > 0 ? Eigen::Vector3d((omega / count) * sum) : Eigen::Vector3d::Zero();
  });
  parallel_for(rows, ctx.threads, [&](std::int64_t t) {
    const auto touching = static_cast<std::size_t>(t);
    p[static_cast<std::size_t>(ws.colliding_particles[static_cast<std::size_t>(ws.touching_rows[touching])])] +=
        ws.deltas[touching];
  });
}
}  // namespace eti::sim::detail
