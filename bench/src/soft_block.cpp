// Problem 4: a soft block of overlapping shape-matching clusters on a floor. Small-strain compression under a
// load on its top layer against F L / (E A) with the effective modulus calibrated at each setting (shape matching's
// stiffness alpha is PBD-like, so E depends on n and k: that is reported, not hidden); |V/V0 - 1| under the load;
// squeeze to 10 % of the thickness by a kinematic plate and release: recovery, no inversion, no NaN.
#include "eti/bench/soft_block.hpp"

#include <cmath>

#include "eti/bench/run.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/sim/builder.hpp"

namespace eti::bench {
using namespace eti::sim;
namespace geo = eti::geometry;

namespace {
constexpr int lattice_n = 6;
constexpr double spacing_m = 0.01;
constexpr double particle_mass_kg = 1e-3;
constexpr double cluster_stiffness = 0.5;

struct Block {
  ModelBuilder builder;
  std::vector<std::int32_t> ids;
};

/// Particles at lattice (i, j, k) -> id i + n (j + n k), j the height; bottom layer resting on the floor.
void add_block(Block& block, double top_extra_mass_kg) {
  std::vector<Eigen::Vector3d> rest;
  for (int k = 0; k < lattice_n; ++k)
    for (int j = 0; j < lattice_n; ++j)
      for (int i = 0; i < lattice_n; ++i) {
        rest.push_back(spacing_m * Eigen::Vector3d(i, j + 0.5, k));
        const double extra = j == lattice_n - 1 ? top_extra_mass_kg / (lattice_n * lattice_n) : 0.0;
        block.ids.push_back(block.builder.add_particle(rest.back(), particle_mass_kg + extra));
      }
  geo::ClusterOptions options;
  options.seed_spacing_m = 2.0 * spacing_m;
  options.member_radius_m = 2.8 * spacing_m;
  for (const auto& cluster : geo::generate_clusters(rest, options))
    block.builder.add_cluster(cluster.members, cluster_stiffness);
  block.builder.settings().particle_radius_m = 0.5 * spacing_m;
  ShapeMaterial floor;
  floor.static_friction = 0.6;
  floor.dynamic_friction = 0.5;
  block.builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), floor);
}

double layer_height(const State& state, int layer) {
  double sum = 0.0;
  for (int k = 0; k < lattice_n; ++k)
    for (int i = 0; i < lattice_n; ++i)
      sum += state.positions_m[static_cast<std::size_t>(i + lattice_n * (layer + lattice_n * k))].y();
  return sum / (lattice_n * lattice_n);
}

/// Volume of the deformed lattice: 6 tetrahedra per cell (signed, so an inverted cell subtracts).
double lattice_volume(const std::vector<Eigen::Vector3d>& x) {
  auto at = [&](int i, int j, int k) { return x[static_cast<std::size_t>(i + lattice_n * (j + lattice_n * k))]; };
  double volume = 0.0;
  for (int k = 0; k + 1 < lattice_n; ++k)
    for (int j = 0; j + 1 < lattice_n; ++j)
      for (int i = 0; i + 1 < lattice_n; ++i) {
        const Eigen::Vector3d p0 = at(i, j, k), p6 = at(i + 1, j + 1, k + 1);
        const Eigen::Vector3d ring[6] = {at(i + 1, j, k),     at(i + 1, j + 1, k), at(i, j + 1, k),
                                         at(i, j + 1, k + 1), at(i, j, k + 1),     at(i + 1, j, k + 1)};
        for (int t = 0; t < 6; ++t) volume += (ring[t] - p0).cross(ring[(t + 1) % 6] - p0).dot(p6 - p0) / 6.0;
      }
  return std::abs(volume);
}

struct Settled {
  double height_m = 0.0;
  double volume_ratio = 0.0;
  double ms_per_frame = 0.0;
};

Settled settle(const SolverPoint& point, double load_kg) {
  Block block;
  apply_point(block.builder, point);
  block.builder.settings().damping_per_s = 5.0;  // settle to the static state within the run
  block.builder.settings().inverted_clusters = InvertedClusterPolicy::recover;
  add_block(block, load_kg);
  const Model model = block.builder.build();
  State state = initial_state(model);
  const double v0 = lattice_volume(state.positions_m);
  Settled out;
  out.ms_per_frame = run_frames(model, state, 120, point, "soft block (compression)");
  out.height_m = layer_height(state, lattice_n - 1) - layer_height(state, 0);
  out.volume_ratio = lattice_volume(state.positions_m) / v0;
  return out;
}
}  // namespace

double soft_block_height_m() { return (lattice_n - 1) * spacing_m; }

BlockCompression block_compression(const SolverPoint& point, double load_kg) {
  const Settled unloaded = settle(point, 0.0);
  const Settled loaded = settle(point, load_kg);
  const Settled doubled = settle(point, 2.0 * load_kg);
  BlockCompression out;
  out.compression_m = unloaded.height_m - loaded.height_m;
  const double area = std::pow(lattice_n * spacing_m, 2);  // each particle carries a spacing^2 column
  const double force = load_kg * 9.81;
  out.effective_modulus_Pa = force * soft_block_height_m() / (area * out.compression_m);
  out.linearity = (unloaded.height_m - doubled.height_m) / (2.0 * out.compression_m);
  out.volume_error = std::abs(loaded.volume_ratio - 1.0);
  out.ms_per_frame = loaded.ms_per_frame;
  return out;
}

BlockSqueeze block_squeeze(const SolverPoint& point) {
  Block block;
  apply_point(block.builder, point);
  block.builder.settings().inverted_clusters = InvertedClusterPolicy::recover;
  add_block(block, 0.0);
  const double plate_half_m = 0.01;
  const double top_m = (lattice_n - 0.5) * spacing_m + 0.5 * spacing_m;
  const std::int32_t plate_frame =
      block.builder.add_frame({Eigen::Vector3d(0.025, top_m + plate_half_m, 0.025), Eigen::Quaterniond::Identity()});
  block.builder.add_shape(geo::Box{Eigen::Vector3d(0.1, plate_half_m, 0.1)}, Pose::identity(), {}, plate_frame);
  const Model model = block.builder.build();
  State state = initial_state(model);
  const double h0 = soft_block_height_m();
  const double squeezed_top = 0.1 * (top_m);  // plate bottom at 10 % of the block's thickness
  StepInputs inputs;
  inputs.frame_poses.resize(1);
  BlockSqueeze out;
  const auto options = execution(point);
  // 30 frames down, 20 held, 10 up and away, 90 free.
  for (int f = 0; f < 150; ++f) {
    double bottom;
    if (f < 30)
      bottom = top_m + (squeezed_top - top_m) * (f + 1) / 30.0;
    else if (f < 50)
      bottom = squeezed_top;
    else if (f < 60)
      bottom = squeezed_top + (0.2 - squeezed_top) * (f - 49) / 10.0;
    else
      bottom = 0.2;
    inputs.frame_poses[0] = {Eigen::Vector3d(0.025, bottom + plate_half_m, 0.025), Eigen::Quaterniond::Identity()};
    if (step(model, state, inputs, options) != SolverStatus::ok) {
      out.failure = state.failure;
      return out;
    }
    if (f == 49) {
      double max_y = 0.0;
      for (const auto& p : state.positions_m) max_y = std::max(max_y, p.y());
      out.squeezed_height_ratio = max_y / top_m;
    }
  }
  out.finite = true;
  for (const auto& p : state.positions_m) out.finite = out.finite && p.allFinite();
  out.recovery = (layer_height(state, lattice_n - 1) - layer_height(state, 0)) / h0;
  out.final_volume_ratio = lattice_volume(state.positions_m) / (h0 * h0 * h0);
  return out;
}

Problem soft_block_problem() {
  Problem problem;
  problem.id = "soft_block";
  problem.title = "soft block, 6x6x6 overlapping clusters (alpha 0.5), 50 g load";
  problem.error_name = "|V/V0 - 1| under load";
  problem.has_pbd_variant = false;  // shape matching has only the PBD-style alpha
  problem.run = [](const SolverPoint& point) {
    const BlockCompression c = block_compression(point, 0.05);
    const BlockSqueeze s = block_squeeze(point);
    PointResult result;
    result.error = c.volume_error;
    result.ms_per_frame = c.ms_per_frame;
    result.figures["compression_m"] = c.compression_m;
    result.figures["effective_modulus_Pa"] = c.effective_modulus_Pa;
    result.figures["linearity_2F"] = c.linearity;
    result.figures["squeezed_height_ratio"] = s.squeezed_height_ratio;
    result.figures["recovery"] = s.recovery;
    result.figures["squeeze_ok"] = s.failure.empty() && s.finite ? 1.0 : 0.0;
    return result;
  };
  return problem;
}
}  // namespace eti::bench
