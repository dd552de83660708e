// Block Gauss-Seidel over distance, particle-attachment and bending constraints (see gauss_seidel.hpp): packed rows,
// no per-constraint indirection, one parallel region and two barriers per iteration.

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "bending_lanes.hpp"
#include "eti/common/error.hpp"
#include "fast_atan.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
namespace {
/// Blocks depend on the particle count only (never on threads): about 1,024 particles each, at most 8.
int block_count_for(std::size_t particles) { return static_cast<int>(std::clamp<std::size_t>(particles / 1024, 1, 8)); }

/// atan(x) for x >= 0 (Cephes atan: reduction to |x| <= 0.66 and a 4/5 rational approximation; within 2 ulp of
/// libm, checked in the tests). Written out because libm's atan2 was a quarter of the cloth's time, and this one
/// gives the same bits on every machine.
inline double atan_nonnegative(double x) {
  constexpr double pi = std::numbers::pi;
  double base = 0.0;
  if (x > 2.414213562373095) {  // tan(3 pi / 8)
    base = 0.5 * pi;
    x = -1.0 / x;
  } else if (x > 0.66) {
    base = 0.25 * pi;
    x = (x - 1.0) / (x + 1.0);
  }
  return base + atan_rational(x);
}
}  // namespace

double fast_atan2(double y, double x) {
  constexpr double pi = std::numbers::pi;
  const double ay = std::abs(y);
  const double ax = std::abs(x);
  if (!(ax > 0.0) && !(ay > 0.0)) return 0.0;
  double angle = ax >= ay ? atan_nonnegative(ay / ax) : 0.5 * pi - atan_nonnegative(ax / ay);
  if (x < 0.0) angle = pi - angle;
  return y < 0.0 ? -angle : angle;
}

namespace {
inline double increment(bool pbd, double value, double c, double gradient_weight, double lambda, double inverse_h2) {
  if (pbd) return -value * c / gradient_weight;
  const double alpha_tilde = value * inverse_h2;
  return (-c - alpha_tilde * lambda) / (gradient_weight + alpha_tilde);
}

inline void project_distance(const PackedDistance& d, double& lambda, Eigen::Vector3d* p, double inverse_h2) {
  const double weight = d.w_a + d.w_b;
  const Eigen::Vector3d delta = p[d.a] - p[d.b];
  const double length = delta.norm();
  if (length < 1e-12) return;  // direction undefined; neighbours will separate them
  const double c = length - d.rest_m;
  const bool stretched = c > 0.0;
  const double dl = increment(stretched ? d.stretch_pbd : d.compress_pbd,
                              stretched ? d.stretch_value : d.compress_value, c, weight, lambda, inverse_h2);
  lambda += dl;
  const Eigen::Vector3d correction = (dl / length) * delta;
  if (d.w_a > 0.0) p[d.a] += d.w_a * correction;
  if (d.w_b > 0.0) p[d.b] -= d.w_b * correction;
}

/// The dihedral angle's gradient (Bridson et al. 2003) as coefficients on the two unnormalised triangle normals:
/// g1 = c1 n1, g2 = c2 n2 (|g1|^2 = c1^2 |n1|^2 without forming g1), g3 and g4 as combinations of n1 and n2.
inline void project_bending(const PackedBending& bc, double& lambda, Eigen::Vector3d* p, double inverse_h2) {
  const Eigen::Vector3d& x1 = p[bc.i1];
  const Eigen::Vector3d& x2 = p[bc.i2];
  const Eigen::Vector3d& x3 = p[bc.i3];
  const Eigen::Vector3d& x4 = p[bc.i4];
  const Eigen::Vector3d e = x4 - x3;
  const Eigen::Vector3d d13 = x1 - x3;
  const Eigen::Vector3d d14 = x1 - x4;
  const Eigen::Vector3d d23 = x2 - x3;
  const Eigen::Vector3d d24 = x2 - x4;
  const Eigen::Vector3d n1 = d13.cross(d14);
  const Eigen::Vector3d n2 = d24.cross(d23);
  const double e_sq = e.squaredNorm();
  const double n1_sq = n1.squaredNorm();
  const double n2_sq = n2.squaredNorm();
  if (e_sq < 1e-24 || n1_sq < 1e-24 || n2_sq < 1e-24) return;
  const double e_length = std::sqrt(e_sq);
  // atan2 is invariant to a common positive factor: (n1 x n2).e / |e| against n1.n2, times |e|.
  const double angle = fast_atan2(n1.cross(n2).dot(e), n1.dot(n2) * e_length);
  // One division for the three reciprocals.
  const double inverse_all = 1.0 / (e_length * n1_sq * n2_sq);
  const double inverse_e = inverse_all * n1_sq * n2_sq;
  const double inverse_n1 = inverse_all * e_length * n2_sq;
  const double inverse_n2 = inverse_all * e_length * n1_sq;
  const double c1 = -e_length * inverse_n1;
  const double c2 = -e_length * inverse_n2;
  const double s31 = -d14.dot(e) * inverse_e * inverse_n1;
  const double s32 = -d24.dot(e) * inverse_e * inverse_n2;
  const double s41 = d13.dot(e) * inverse_e * inverse_n1;
  const double s42 = d23.dot(e) * inverse_e * inverse_n2;
  const Eigen::Vector3d g3 = s31 * n1 + s32 * n2;
  const Eigen::Vector3d g4 = s41 * n1 + s42 * n2;
  const double weight =
      bc.w1 * c1 * c1 * n1_sq + bc.w2 * c2 * c2 * n2_sq + bc.w3 * g3.squaredNorm() + bc.w4 * g4.squaredNorm();
  if (weight < 1e-30) return;
  const double c = wrap_angle(angle - bc.rest_rad);
  const double dl = increment(bc.pbd, bc.value, c, weight, lambda, inverse_h2);
  lambda += dl;
  if (bc.w1 > 0.0) p[bc.i1] += (bc.w1 * dl * c1) * n1;
  if (bc.w2 > 0.0) p[bc.i2] += (bc.w2 * dl * c2) * n2;
  if (bc.w3 > 0.0) p[bc.i3] += (bc.w3 * dl) * g3;
  if (bc.w4 > 0.0) p[bc.i4] += (bc.w4 * dl) * g4;
}

/// Bending rows k .. k + N - 1 side by side (no lambda here: a lambda's body would be compiled apart, without AVX2).
template <int N>
[[gnu::always_inline]] inline void project_bending_group(GaussSeidelPlan& plan, std::size_t k, Eigen::Vector3d* p,
                                                         double inverse_h2) {
  std::array<const PackedBending*, N> packed;
  std::array<double*, N> lambdas;
  for (std::size_t l = 0; l < static_cast<std::size_t>(N); ++l) {
    packed[l] = &plan.bendings[k + l];
    lambdas[l] = &plan.bending_lambdas[k + l];
  }
  lanes::Rows<N>::project(packed, lambdas, p, inverse_h2);
}

/// Bending rows [begin, end) of one range with the given kernel (all inlined, so that the AVX2 entry point below
/// compiles all of it for AVX2).
template <BendingKernel Kernel>
[[gnu::always_inline]] inline void run_bendings(GaussSeidelPlan& plan, std::size_t begin, std::size_t end,
                                                Eigen::Vector3d* p, double inverse_h2) {
  for (std::size_t k = begin; k < end;) {
    const std::uint8_t group = Kernel == BendingKernel::scalar ? 1 : plan.bending_lanes[k];
    if (group == 4 && Kernel == BendingKernel::lanes4) {
      project_bending_group<4>(plan, k, p, inverse_h2);
    } else if (group == 4) {
      project_bending_group<2>(plan, k, p, inverse_h2);
      project_bending_group<2>(plan, k + 2, p, inverse_h2);
    } else if (group == 2) {
      project_bending_group<2>(plan, k, p, inverse_h2);
    } else {
      project_bending(plan.bendings[k], plan.bending_lambdas[k], p, inverse_h2);
    }
    k += group;
  }
}

[[gnu::target("avx2")]] void run_bendings_avx2(GaussSeidelPlan& plan, std::size_t begin, std::size_t end,
                                               Eigen::Vector3d* p, double inverse_h2) {
  run_bendings<BendingKernel::lanes4>(plan, begin, end, p, inverse_h2);
}

BendingKernel widest_bending_kernel() {
  return __builtin_cpu_supports("avx2") ? BendingKernel::lanes4 : BendingKernel::lanes2;
}

/// Distances then bendings of one range pair (a block, or the boundary).
void run_rows(GaussSeidelPlan& plan, int range, Eigen::Vector3d* p, double inverse_h2, BendingKernel kernel) {
  const auto r = static_cast<std::size_t>(range);
  for (auto k = static_cast<std::size_t>(plan.distance_starts[r]);
       k < static_cast<std::size_t>(plan.distance_starts[r + 1]); ++k)
    project_distance(plan.distances[k], plan.distance_lambdas[k], p, inverse_h2);
  const auto begin = static_cast<std::size_t>(plan.bending_starts[r]);
  const auto end = static_cast<std::size_t>(plan.bending_starts[r + 1]);
  switch (kernel) {
    case BendingKernel::lanes4:
      run_bendings_avx2(plan, begin, end, p, inverse_h2);
      break;
    case BendingKernel::widest:  // resolved before the step: never reaches here
    case BendingKernel::lanes2:
      run_bendings<BendingKernel::lanes2>(plan, begin, end, p, inverse_h2);
      break;
    case BendingKernel::scalar:
      run_bendings<BendingKernel::scalar>(plan, begin, end, p, inverse_h2);
      break;
  }
}
}  // namespace

namespace {
// Which block of the plan a row belongs to: the block holding every movable particle of the row, `blocks` when they
// span blocks (the boundary range), -1 when nothing can move.
struct RowBlocks {
  const std::vector<double>& inverse_masses;
  std::size_t particles;
  int blocks;
  int block_of(std::int32_t particle) const {
    return static_cast<int>(static_cast<std::int64_t>(particle) * blocks / static_cast<std::int64_t>(particles));
  }
  int range_of(std::initializer_list<std::int32_t> row) const {
    int range = -1;
    for (const std::int32_t particle : row) {
      if (inverse_masses[static_cast<std::size_t>(particle)] == 0.0) continue;
      const int b = block_of(particle);
      if (range == -1) {
        range = b;
      } else if (range != b) {
        return blocks;
      }
    }
    return range;
  }
};

// The distance (which 0) or attachment (1) rows in colouring order, each into its block's range.
void pack_distances(const Model& model, const RowBlocks& rows, const std::vector<DistanceConstraint>& list,
                    std::uint8_t which, std::vector<std::vector<PackedDistance>>& ranges) {
  const auto& w = model.inverse_masses_per_kg;
  const auto& order = which == 0 ? model.distance_colouring.order : model.attachment_colouring.order;
  for (std::size_t kk = 0; kk < list.size(); ++kk) {
    const auto k = static_cast<std::size_t>(order[kk]);
    const DistanceConstraint& d = list[k];
    const int range = rows.range_of({d.a, d.b});
    if (range < 0) continue;
    ranges[static_cast<std::size_t>(range)].push_back(
        {d.a, d.b, w[static_cast<std::size_t>(d.a)], w[static_cast<std::size_t>(d.b)], d.rest_length_m, d.stretch.value,
         d.compress.value, static_cast<std::uint8_t>(d.stretch.kind == Stiffness::Kind::pbd),
         static_cast<std::uint8_t>(d.compress.kind == Stiffness::Kind::pbd), which, static_cast<std::int32_t>(k)});
  }
}

void pack_bendings(const Model& model, const RowBlocks& rows, std::vector<std::vector<PackedBending>>& ranges) {
  const auto& w = model.inverse_masses_per_kg;
  for (std::size_t kk = 0; kk < model.bendings.size(); ++kk) {
    const auto k = static_cast<std::size_t>(model.bending_colouring.order[kk]);
    const BendingConstraint& b = model.bendings[k];
    const int range = rows.range_of({b.wing_a, b.wing_b, b.edge_a, b.edge_b});
    if (range < 0) continue;
    ranges[static_cast<std::size_t>(range)].push_back(
        {b.wing_a, b.wing_b, b.edge_a, b.edge_b, w[static_cast<std::size_t>(b.wing_a)],
         w[static_cast<std::size_t>(b.wing_b)], w[static_cast<std::size_t>(b.edge_a)],
         w[static_cast<std::size_t>(b.edge_b)], b.rest_angle_rad, b.stiffness.value,
         static_cast<std::uint8_t>(b.stiffness.kind == Stiffness::Kind::pbd), static_cast<std::int32_t>(k)});
  }
}

// Whether bending rows first..first+count share no movable particle.
bool independent_bendings(const GaussSeidelPlan& plan, const std::vector<double>& w, std::size_t first,
                          std::size_t count) {
  for (std::size_t a = first; a < first + count; ++a)
    for (std::size_t b = a + 1; b < first + count; ++b) {
      const PackedBending& row_a = plan.bendings[a];
      const PackedBending& row_b = plan.bendings[b];
      for (const std::int32_t i : {row_a.i1, row_a.i2, row_a.i3, row_a.i4}) {
        if (w[static_cast<std::size_t>(i)] == 0.0) continue;
        for (const std::int32_t j : {row_b.i1, row_b.i2, row_b.i3, row_b.i4})
          if (i == j) return false;
      }
    }
  return true;
}

// Groups of 4 (else 2) consecutive bending rows of one range that share no movable particle, taken greedily from the
// range's start: projected side by side (bending_lanes.hpp).
void group_bending_lanes(GaussSeidelPlan& plan, const std::vector<double>& w) {
  plan.bending_lanes.assign(plan.bendings.size(), 1);
  for (int r = 0; r <= plan.block_count; ++r) {
    const auto end = static_cast<std::size_t>(plan.bending_starts[static_cast<std::size_t>(r) + 1]);
    for (auto k = static_cast<std::size_t>(plan.bending_starts[static_cast<std::size_t>(r)]); k < end;) {
      std::uint8_t lanes = 1;
      if (k + 4 <= end && independent_bendings(plan, w, k, 4)) {
        lanes = 4;
      } else if (k + 2 <= end && independent_bendings(plan, w, k, 2)) {
        lanes = 2;
      }
      plan.bending_lanes[k] = lanes;
      k += lanes;
    }
  }
}
}  // namespace

void plan_gauss_seidel(const Model& model, Workspace& ws) {
  GaussSeidelPlan& plan = ws.gauss_seidel;
  plan = GaussSeidelPlan{};
  const std::size_t n = model.particle_count();
  const int blocks = block_count_for(n);
  plan.block_count = blocks;
  const RowBlocks rows{model.inverse_masses_per_kg, n, blocks};
  std::vector<std::vector<PackedDistance>> distance_ranges(static_cast<std::size_t>(blocks) + 1);
  std::vector<std::vector<PackedBending>> bending_ranges(static_cast<std::size_t>(blocks) + 1);
  pack_distances(model, rows, model.distances, 0, distance_ranges);
  pack_distances(model, rows, model.particle_attachments, 1, distance_ranges);
  pack_bendings(model, rows, bending_ranges);
  plan.distance_starts.push_back(0);
  plan.bending_starts.push_back(0);
  for (int r = 0; r <= blocks; ++r) {
    const auto& ds = distance_ranges[static_cast<std::size_t>(r)];
    const auto& bs = bending_ranges[static_cast<std::size_t>(r)];
    plan.distances.insert(plan.distances.end(), ds.begin(), ds.end());
    plan.bendings.insert(plan.bendings.end(), bs.begin(), bs.end());
    plan.distance_starts.push_back(static_cast<std::int32_t>(plan.distances.size()));
    plan.bending_starts.push_back(static_cast<std::int32_t>(plan.bendings.size()));
  }
  group_bending_lanes(plan, model.inverse_masses_per_kg);
  plan.distance_lambdas.assign(plan.distances.size(), 0.0);
  plan.bending_lambdas.assign(plan.bendings.size(), 0.0);
}

void reset_gauss_seidel_lambdas(Workspace& ws) {
  std::fill(ws.gauss_seidel.distance_lambdas.begin(), ws.gauss_seidel.distance_lambdas.end(), 0.0);
  std::fill(ws.gauss_seidel.bending_lambdas.begin(), ws.gauss_seidel.bending_lambdas.end(), 0.0);
}

void project_gauss_seidel(SubstepContext& ctx) {
  GaussSeidelPlan& plan = ctx.ws.gauss_seidel;
  Eigen::Vector3d* p = ctx.ws.predicted.data();
  const double inverse_h2 = 1.0 / (ctx.h * ctx.h);
  const BendingKernel kernel = ctx.bending_kernel;
  const int blocks = plan.block_count;
  const auto rows = static_cast<std::int64_t>(plan.distances.size() + plan.bendings.size());
  // A row is a few dozen flops: the ETI scene's 1,200 tube and spring rows took 8 us serially per sweep and 21 us
  // on two threads (the team's wake-up and the blocks' cache lines moving between cores), so teams start at 4096.
  const Parallelism team{ctx.threads.threads, 4 * ctx.threads.min_items, ctx.threads.policy};
  if (blocks == 1 || team.serial(rows)) {
    for (int r = 0; r <= blocks; ++r) run_rows(plan, r, p, inverse_h2, kernel);
    return;
  }
  auto block = [&](std::int64_t b) { run_rows(plan, static_cast<int>(b), p, inverse_h2, kernel); };
  run_chunks(blocks, ctx.threads, block);
  run_rows(plan, blocks, p, inverse_h2, kernel);  // the boundary rows, after every block
}

BendingKernel resolve_bending_kernel(BendingKernel requested) {
  if (requested == BendingKernel::widest) return widest_bending_kernel();
  if (requested == BendingKernel::lanes4 && widest_bending_kernel() != BendingKernel::lanes4)
    throw eti::Error("the 4-lane bending kernel needs a CPU with AVX2");
  return requested;
}

void store_gauss_seidel_lambdas(SubstepContext& ctx) {
  const GaussSeidelPlan& plan = ctx.ws.gauss_seidel;
  State& state = ctx.state;
  for (std::size_t k = 0; k < plan.distances.size(); ++k) {
    const PackedDistance& d = plan.distances[k];
    (d.list == 0 ? state.distance_lambdas : state.attachment_lambdas)[static_cast<std::size_t>(d.index)] =
        plan.distance_lambdas[k];
  }
  for (std::size_t k = 0; k < plan.bendings.size(); ++k)
    state.bending_lambdas[static_cast<std::size_t>(plan.bendings[k].index)] = plan.bending_lambdas[k];
}
}  // namespace eti::sim::detail
