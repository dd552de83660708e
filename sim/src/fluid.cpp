// Position-based fluids (Macklin & Mueller 2013; seed 4.5.5): unilateral density constraints rho_i / rho_0 - 1 <= 0
// (seed eq. 4.22) with poly6 density and spiky gradients, artificial-pressure tensile correction, XSPH viscosity and
// optional vorticity confinement. Jacobi: every particle computes from the same positions, then all move.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
namespace {
struct Kernels {
  double h, h2, poly6_scale, spiky_scale;
  explicit Kernels(double radius)
      : h(radius),
        h2(radius * radius),
        poly6_scale(315.0 / (64.0 * std::numbers::pi * std::pow(radius, 9))),
        spiky_scale(-45.0 / (std::numbers::pi * std::pow(radius, 6))) {}
  double poly6(double r2) const {
    if (r2 >= h2) return 0.0;
    const double d = h2 - r2;
    return poly6_scale * d * d * d;
  }
  /// Gradient of the spiky kernel with respect to the first point of `delta` = p_i - p_j.
  Eigen::Vector3d spiky_gradient(const Eigen::Vector3d& delta, double r) const {
    if (r >= h || r < 1e-12) return Eigen::Vector3d::Zero();
    const double d = h - r;
    return (spiky_scale * d * d / r) * delta;
  }
};

/// Spiky gradient for the pair (i, j), with a fixed direction for (nearly) coincident particles: walls can project
/// several particles onto the same corner point, where the gradient direction is undefined and they would never part.
Eigen::Vector3d pair_gradient(const Kernels& kernels, const Eigen::Vector3d& delta, double r, std::size_t i,
                              std::size_t j) {
  if (r >= 1e-6 * kernels.h) return kernels.spiky_gradient(delta, r);
  const std::size_t low = std::min(i, j);
  const std::size_t high = std::max(i, j);
  std::uint64_t bits = (static_cast<std::uint64_t>(low) << 32) ^ static_cast<std::uint64_t>(high);
  bits = (bits ^ (bits >> 30)) * 0xbf58476d1ce4e5b9ULL;
  bits = (bits ^ (bits >> 27)) * 0x94d049bb133111ebULL;
  const Eigen::Vector3d direction(static_cast<double>(bits & 0xffff) - 32767.5,
                                  static_cast<double>((bits >> 16) & 0xffff) - 32767.5,
                                  static_cast<double>((bits >> 32) & 0xffff) - 32767.5);
  const double sign = i < j ? 1.0 : -1.0;  // antisymmetric, like the true gradient
  return (sign * kernels.spiky_scale * kernels.h2 / direction.norm()) * direction;
}

template <class Visit>
void for_each_fluid_neighbour(const Workspace& ws, std::size_t row, Visit&& visit) {
  for (auto k = static_cast<std::size_t>(ws.fluid_neighbours.offsets[row]);
       k < static_cast<std::size_t>(ws.fluid_neighbours.offsets[row + 1]); ++k)
    visit(static_cast<std::size_t>(ws.fluid_neighbours.indices[k]));
}

double density_at(const Model& model, const Workspace& ws, const Kernels& kernels,
                  const std::vector<Eigen::Vector3d>& p, std::size_t row) {
  const auto i = static_cast<std::size_t>(ws.fluid_rows[row]);
  double sum = kernels.poly6(0.0);
  for_each_fluid_neighbour(ws, row, [&](std::size_t j) { sum += kernels.poly6((p[i] - p[j]).squaredNorm()); });
  return model.masses_kg[i] * sum;
}
}  // namespace

void project_fluid_density(SubstepContext& ctx) {
  const Model& model = ctx.model;
  const FluidSettings& fluid = *model.fluid;
  Workspace& ws = ctx.ws;
  auto& p = ws.predicted;
  const Kernels kernels(fluid.kernel_radius_m);
  const auto rows = static_cast<std::int64_t>(ws.fluid_rows.size());
  if (rows == 0) return;
  const double volume = model.masses_kg[static_cast<std::size_t>(model.fluid_particles.front())] /
                        fluid.rest_density_kg_per_m3;  // m / rho_0: the gradient scale of C_i
  const double epsilon = fluid.relaxation * model.fluid_gradient_scale;
  // Per substep, not per projection (FluidSettings::tensile_reference_substep_s): exact 1 at and above the reference.
  const double h_ratio = ctx.h / fluid.tensile_reference_substep_s;
  const double tensile_scale = fluid.tensile_k / model.fluid_gradient_scale *
                               (h_ratio < 1.0 ? h_ratio * h_ratio : 1.0) /
                               static_cast<double>(model.settings.fluid_iteration_count());
  const double dq = fluid.tensile_dq_ratio * kernels.h;
  const double w_dq = kernels.poly6(dq * dq);
  const int integer_n = fluid.tensile_n == 4.0 ? 4 : 0;  // the usual n = 4 without std::pow in the inner loop
  const auto& offsets = ws.fluid_neighbours.offsets;
  const auto& neighbours = ws.fluid_neighbours.indices;
  const Parallelism row_sweeps = ctx.threads.heavier(kFluidRowWeight);
  // Pass 1 (one sweep over each row's neighbours): density, lambda, and per pair the spiky gradient and the tensile
  // term, kept for pass 2 (the positions do not change between the passes: Jacobi).
  parallel_for(rows, row_sweeps, [&](std::int64_t r) {
    const auto row = static_cast<std::size_t>(r);
    const auto i = static_cast<std::size_t>(ws.fluid_rows[row]);
    double sum = kernels.poly6(0.0);
    Eigen::Vector3d gradient_i = Eigen::Vector3d::Zero();
    double sum_sq = 0.0;
    for (auto k = static_cast<std::size_t>(offsets[row]); k < static_cast<std::size_t>(offsets[row + 1]); ++k) {
      const auto j = static_cast<std::size_t>(neighbours[k]);
      const Eigen::Vector3d delta = p[i] - p[j];
      const double distance_sq = delta.squaredNorm();
      const double w_ij = kernels.poly6(distance_sq);
      sum += w_ij;
      const Eigen::Vector3d g = pair_gradient(kernels, delta, std::sqrt(distance_sq), i, j);
      ws.fluid_pair_gradients[k] = g;
      double s_corr = 0.0;
      if (tensile_scale > 0.0) {
        const double ratio = w_ij / w_dq;
        s_corr =
            -tensile_scale * (integer_n == 4 ? (ratio * ratio) * (ratio * ratio) : std::pow(ratio, fluid.tensile_n));
      }
      ws.fluid_pair_tensile[k] = s_corr;
      const Eigen::Vector3d scaled = volume * g;
      gradient_i += scaled;
      sum_sq += scaled.squaredNorm();
    }
    const double density = model.masses_kg[i] * sum;
    ws.fluid_densities[row] = density;
    const double c = density / fluid.rest_density_kg_per_m3 - 1.0;
    if (c <= 0.0) {
      ws.fluid_lambdas[row] = 0.0;
      return;
    }
    sum_sq += gradient_i.squaredNorm();
    ws.fluid_lambdas[row] = -c / (sum_sq + epsilon);
  });
  // Pass 2: corrections from the cached pair terms (no square roots, no kernels).
  parallel_for(rows, row_sweeps, [&](std::int64_t r) {
    const auto row = static_cast<std::size_t>(r);
    const double lambda_i = ws.fluid_lambdas[row];
    Eigen::Vector3d correction = Eigen::Vector3d::Zero();
    for (auto k = static_cast<std::size_t>(offsets[row]); k < static_cast<std::size_t>(offsets[row + 1]); ++k) {
      const double lambda_j = ws.fluid_lambdas[static_cast<std::size_t>(ws.fluid_neighbour_rows[k])];
      correction += (lambda_i + lambda_j + ws.fluid_pair_tensile[k]) * ws.fluid_pair_gradients[k];
    }
    ws.deltas_fluid[row] = volume * correction;
  });
  parallel_for(rows, ctx.threads, [&](std::int64_t r) {
    const auto row = static_cast<std::size_t>(r);
    p[static_cast<std::size_t>(ws.fluid_rows[row])] += ws.deltas_fluid[row];
  });
}

void apply_fluid_velocity_effects(SubstepContext& ctx) {
  const Model& model = ctx.model;
  const FluidSettings& fluid = *model.fluid;
  if (fluid.xsph_viscosity == 0.0 && fluid.vorticity_epsilon == 0.0) return;
  Workspace& ws = ctx.ws;
  const auto& x = ctx.state.positions_m;
  auto& v = ctx.state.velocities_m_per_s;
  const Kernels kernels(fluid.kernel_radius_m);
  const auto rows = static_cast<std::int64_t>(ws.fluid_rows.size());
  const double mass = model.masses_kg[static_cast<std::size_t>(model.fluid_particles.front())];
  const Parallelism row_sweeps = ctx.threads.heavier(kFluidRowWeight);
  // Densities at the committed positions weight each neighbour by its volume m / rho_j.
  parallel_for(rows, row_sweeps, [&](std::int64_t r) {
    ws.fluid_densities[static_cast<std::size_t>(r)] = density_at(model, ws, kernels, x, static_cast<std::size_t>(r));
  });
  auto density_of = [&](std::size_t j) {
    return ws.fluid_densities[static_cast<std::size_t>(ws.fluid_row_of_particle[j])];
  };
  if (fluid.vorticity_epsilon > 0.0) {
    parallel_for(rows, row_sweeps, [&](std::int64_t r) {
      const auto row = static_cast<std::size_t>(r);
      const auto i = static_cast<std::size_t>(ws.fluid_rows[row]);
      Eigen::Vector3d omega = Eigen::Vector3d::Zero();
      for_each_fluid_neighbour(ws, row, [&](std::size_t j) {
        const Eigen::Vector3d delta = x[i] - x[j];
        // grad_{p_j} W(p_i - p_j) = -spiky_gradient(p_i - p_j)
        omega += (mass / density_of(j)) * (v[j] - v[i]).cross(-kernels.spiky_gradient(delta, delta.norm()));
      });
      ws.fluid_vorticities[row] = omega;
    });
  }
  parallel_for(rows, row_sweeps, [&](std::int64_t r) {
    const auto row = static_cast<std::size_t>(r);
    const auto i = static_cast<std::size_t>(ws.fluid_rows[row]);
    Eigen::Vector3d viscous = Eigen::Vector3d::Zero();
    Eigen::Vector3d eta = Eigen::Vector3d::Zero();
    for_each_fluid_neighbour(ws, row, [&](std::size_t j) {
      const Eigen::Vector3d delta = x[i] - x[j];
      const double volume_j = mass / density_of(j);
      viscous += (volume_j * kernels.poly6(delta.squaredNorm())) * (v[j] - v[i]);
      if (fluid.vorticity_epsilon > 0.0)
        eta += volume_j * ws.fluid_vorticities[static_cast<std::size_t>(ws.fluid_row_of_particle[j])].norm() *
               kernels.spiky_gradient(delta, delta.norm());
    });
    Eigen::Vector3d velocity = v[i] + fluid.xsph_viscosity * viscous;
    const double eta_norm = eta.norm();
    if (fluid.vorticity_epsilon > 0.0 && eta_norm > 1e-12)
      velocity += (ctx.h * fluid.vorticity_epsilon) * (eta / eta_norm).cross(ws.fluid_vorticities[row]);
    ws.fluid_velocities[row] = velocity;
  });
  parallel_for(rows, ctx.threads, [&](std::int64_t r) {
    const auto row = static_cast<std::size_t>(r);
    v[static_cast<std::size_t>(ws.fluid_rows[row])] = ws.fluid_velocities[row];
  });
}

double lattice_gradient_scale(const FluidSettings& fluid, double particle_mass_kg) {
  const Kernels kernels(fluid.kernel_radius_m);
  const double volume = particle_mass_kg / fluid.rest_density_kg_per_m3;
  const double spacing = std::cbrt(volume);
  const int reach = static_cast<int>(std::ceil(kernels.h / spacing));
  double sum = 0.0;  // the self term |sum_j grad W|^2 vanishes by symmetry
  for (int k = -reach; k <= reach; ++k)
    for (int j = -reach; j <= reach; ++j)
      for (int i = -reach; i <= reach; ++i) {
        const Eigen::Vector3d delta = spacing * Eigen::Vector3d(i, j, k);
        sum += (volume * kernels.spiky_gradient(delta, delta.norm())).squaredNorm();
      }
  return sum;
}

void compute_fluid_residuals(const Model& model, State& state, Workspace& ws, const Parallelism& threads) {
  const Kernels kernels(model.fluid->kernel_radius_m);
  const auto rows = static_cast<std::int64_t>(ws.fluid_rows.size());
  parallel_for(rows, threads, [&](std::int64_t r) {
    ws.fluid_densities[static_cast<std::size_t>(r)] =
        density_at(model, ws, kernels, state.positions_m, static_cast<std::size_t>(r));
  });
  double sum = 0.0;
  double worst = 0.0;
  for (std::int64_t r = 0; r < rows; ++r) {  // serial, in particle order: the same sum every time
    const double ratio = ws.fluid_densities[static_cast<std::size_t>(r)] / model.fluid->rest_density_kg_per_m3;
    sum += ratio;
    worst = std::max(worst, ratio - 1.0);
  }
  state.residuals.fluid_mean_density_ratio = rows > 0 ? sum / static_cast<double>(rows) : 0.0;
  state.residuals.fluid_max_compression = worst;
}
}  // namespace eti::sim::detail
