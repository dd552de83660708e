// Problem 6: position-based fluids. (a) A hydrostatic column at rest in a box: mean and max rho/rho0 - 1 and the
// density rising with depth (PBF's pressure proxy). (b) A dam break (column width a, height 2a) against the surge
// front of Martin & Moyce (1952), Phil. Trans. R. Soc. A 244, 312-324, figure 3, n^2 = 2, a = 2.25 in, as digitised
// in PySPH (pysph/examples/db_exp_data.py, mm_data_2): T = t sqrt(2 g / a), Z = front / a.
#include "eti/bench/fluid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "eti/bench/run.hpp"
#include "eti/sim/builder.hpp"

namespace eti::bench {
using namespace eti::sim;
namespace geo = eti::geometry;

namespace {
constexpr double spacing_m = 0.02;
constexpr double rest_density = 1000.0;

// (T, Z) of Martin & Moyce 1952, fig. 3, n^2 = 2, a = 2.25 in: the points up to T = 3.4 (front inside our tank).
constexpr std::array<std::array<double, 2>, 5> martin_moyce = {
    {{0.832, 1.217}, {1.219, 1.474}, {1.997, 2.292}, {2.547, 2.995}, {3.345, 4.134}}};

void add_box_walls(ModelBuilder& builder, const Eigen::Vector3d& size) {
  ShapeMaterial wall;
  wall.margin_m = 0.5 * spacing_m;  // particles moving toward a wall during the iterations are caught
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitX(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitX(), -size.x()}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitZ(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitZ(), -size.z()}, Pose::identity(), wall);
}

FluidSettings water() {
  FluidSettings fluid;
  fluid.rest_density_kg_per_m3 = rest_density;
  fluid.kernel_radius_m = 2.0 * spacing_m;
  fluid.xsph_viscosity = 0.02;
  return fluid;
}

void add_column(ModelBuilder& builder, int nx, int ny, int nz, double lift_m) {
  const Phase liquid{0, phase_flags::fluid};
  const double mass = rest_density * spacing_m * spacing_m * spacing_m;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        builder.add_particle(
            (Eigen::Vector3d(i, j, k) + Eigen::Vector3d::Constant(0.5)) * spacing_m + Eigen::Vector3d(0.0, lift_m, 0.0),
            mass, liquid);
}

double poly6(double r2, double h) {
  const double h2 = h * h;
  if (r2 >= h2) return 0.0;
  const double d = h2 - r2;
  return 315.0 / (64.0 * std::numbers::pi * std::pow(h, 9)) * d * d * d;
}
}  // namespace

eti::sim::Model hydrostatic_model(const SolverPoint& point, int nx, int ny, int nz, double lift_m) {
  ModelBuilder builder;
  apply_point(builder, point);
  builder.settings().particle_radius_m = 0.5 * spacing_m;
  builder.set_fluid(water());
  add_column(builder, nx, ny, nz, lift_m);
  add_box_walls(builder, Eigen::Vector3d(nx * spacing_m, 0.0, nz * spacing_m));
  return builder.build();
}

Hydrostatic hydrostatic_column(const SolverPoint& point, int frames) {
  constexpr int nx = 6, ny = 12, nz = 6;
  const Model model = hydrostatic_model(point, nx, ny, nz, 0.0);
  State state = initial_state(model);
  Hydrostatic out;
  out.ms_per_frame = run_frames(model, state, frames, point, "hydrostatic column");
  out.mean_density_error = state.residuals.fluid_mean_density_ratio - 1.0;
  out.max_compression = state.residuals.fluid_max_compression;
  // Density of interior particles (a full kernel support inside the fluid) in a lower and an upper band.
  const double h = model.fluid->kernel_radius_m;
  const double mass = model.masses_kg.front();
  double top = 0.0;
  for (const auto& p : state.positions_m) top = std::max(top, p.y());
  out.column_height_m = top;
  double lower = 0.0, upper = 0.0, interior = 0.0;
  int n_lower = 0, n_upper = 0, n_interior = 0;
  for (const auto& p : state.positions_m) {
    const bool inside_xz = p.x() > h && p.x() < nx * spacing_m - h && p.z() > h && p.z() < nz * spacing_m - h;
    if (!inside_xz) continue;
    double rho = 0.0;
    for (const auto& q : state.positions_m) rho += mass * poly6((p - q).squaredNorm(), h);
    if (p.y() > h && p.y() < top - h) {
      interior += rho;
      ++n_interior;
    }
    if (p.y() > h && p.y() < h + 0.25 * top) {
      lower += rho;
      ++n_lower;
    } else if (p.y() > 0.5 * top && p.y() < top - h) {
      upper += rho;
      ++n_upper;
    }
  }
  out.interior_density_error = n_interior ? interior / n_interior / rest_density - 1.0 : 1.0;
  out.lower_density_ratio = n_lower ? lower / n_lower / rest_density : 0.0;
  out.upper_density_ratio = n_upper ? upper / n_upper / rest_density : 0.0;
  return out;
}

DamBreak dam_break(const SolverPoint& point) {
  // Column a = 0.1 m wide (x), 2a high, 0.06 m deep (z), in a 0.6 m tank.
  constexpr int nx = 5, ny = 10, nz = 3;
  const double a = nx * spacing_m;
  ModelBuilder builder;
  apply_point(builder, point);
  builder.settings().particle_radius_m = 0.5 * spacing_m;
  builder.set_fluid(water());
  add_column(builder, nx, ny, nz, 0.0);
  add_box_walls(builder, Eigen::Vector3d(0.6, 0.0, nz * spacing_m));
  const Model model = builder.build();
  State state = initial_state(model);
  const double g = std::abs(model.settings.gravity_m_per_s2.y());
  const double time_scale = std::sqrt(2.0 * g / a);  // T = t * time_scale
  std::vector<double> t_dimless{0.0}, z_dimless{1.0};
  DamBreak out;
  double total_ms = 0.0;
  int frames = 0;
  while (t_dimless.back() < martin_moyce.back()[0] + 0.2) {
    total_ms += run_frames(model, state, 1, point, "dam break");
    ++frames;
    double front = 0.0;
    for (const auto& p : state.positions_m) front = std::max(front, p.x() + 0.5 * spacing_m);
    t_dimless.push_back(state.time_s * time_scale);
    z_dimless.push_back(front / a);
  }
  out.ms_per_frame = total_ms / frames;
  double sum = 0.0;
  for (const auto& [t, z] : martin_moyce) {
    const auto it = std::lower_bound(t_dimless.begin(), t_dimless.end(), t);
    const std::size_t i = static_cast<std::size_t>(it - t_dimless.begin());
    const double f = (t - t_dimless[i - 1]) / (t_dimless[i] - t_dimless[i - 1]);
    const double z_sim = z_dimless[i - 1] + f * (z_dimless[i] - z_dimless[i - 1]);
    out.points.push_back({t, z, z_sim});
    sum += std::pow((z_sim - z) / z, 2);
  }
  out.rms_relative_error = std::sqrt(sum / martin_moyce.size());
  return out;
}

Problem hydrostatic_problem() {
  Problem problem;
  problem.id = "pbf_hydrostatic";
  problem.title = "PBF hydrostatic column 6x12x6, 2 s";
  problem.error_name = "abs(interior mean rho/rho0 - 1) after 2 s";
  problem.has_pbd_variant = false;  // the density constraint has one formulation
  problem.run = [](const SolverPoint& point) {
    const Hydrostatic h = hydrostatic_column(point, 120);
    PointResult result;
    result.error = std::abs(h.interior_density_error);
    result.figures["max_compression"] = h.max_compression;
    result.ms_per_frame = h.ms_per_frame;
    result.figures["mean_density_error"] = h.mean_density_error;
    result.figures["interior_density_error"] = h.interior_density_error;
    result.figures["lower_density_ratio"] = h.lower_density_ratio;
    result.figures["upper_density_ratio"] = h.upper_density_ratio;
    result.figures["column_height_m"] = h.column_height_m;
    return result;
  };
  return problem;
}

Problem dam_break_problem() {
  Problem problem;
  problem.id = "pbf_dam_break";
  problem.title = "PBF dam break (n^2 = 2) vs Martin & Moyce 1952";
  problem.error_name = "RMS relative surge-front error, T <= 3.35";
  problem.has_pbd_variant = false;
  problem.run = [](const SolverPoint& point) {
    const DamBreak d = dam_break(point);
    PointResult result;
    result.error = d.rms_relative_error;
    result.ms_per_frame = d.ms_per_frame;
    for (const auto& p : d.points) result.figures["Z_sim_at_T" + std::to_string(p.t).substr(0, 5)] = p.z_sim;
    return result;
  };
  return problem;
}
}  // namespace eti::bench
