// The per-frame residual of every bending constraint (its angle from rest), four at a time where the CPU has AVX2
// (bending_lanes.hpp; the same bits as dihedral_angle one by one): with the rows' projection vectorised, the
// residuals of a bending cloth were a seventh of its step.
#include "bending_lanes.hpp"
#include "parallel.hpp"
#include "solver_parts.hpp"

namespace eti::sim::detail {
namespace {
template <int N>
[[gnu::always_inline]] inline void residuals_of_group(const Model& model, const Eigen::Vector3d* x, std::size_t first,
                                                      double* out) {
  std::array<const BendingConstraint*, N> rows;
  for (std::size_t l = 0; l < static_cast<std::size_t>(N); ++l) rows[l] = &model.bendings[first + l];
  const auto angles = lanes::Rows<N>::dihedral_angles(rows, x);
  for (std::size_t l = 0; l < static_cast<std::size_t>(N); ++l)
    out[first + l] = wrap_angle(angles[static_cast<int>(l)] - rows[l]->rest_angle_rad);
}

[[gnu::target("avx2")]] void residuals_of_group_avx2(const Model& model, const Eigen::Vector3d* x, std::size_t first,
                                                     double* out) {
  residuals_of_group<4>(model, x, first, out);
}
}  // namespace

void compute_bending_residuals(const Model& model, const std::vector<Eigen::Vector3d>& x, std::vector<double>& out,
                               const Parallelism& threads, BendingKernel bending_kernel) {
  const std::size_t count = model.bendings.size();
  out.resize(count);
  const bool wide = bending_kernel == BendingKernel::lanes4;
  const std::size_t groups = count / 4;
  parallel_for(static_cast<std::int64_t>(groups), threads, [&](std::int64_t g) {
    const std::size_t first = 4 * static_cast<std::size_t>(g);
    if (wide) {
      residuals_of_group_avx2(model, x.data(), first, out.data());
    } else {
      residuals_of_group<2>(model, x.data(), first, out.data());
      residuals_of_group<2>(model, x.data(), first + 2, out.data());
    }
  });
  for (std::size_t k = 4 * groups; k < count; ++k) {
    const BendingConstraint& b = model.bendings[k];
    out[k] = wrap_angle(dihedral_angle(x[static_cast<std::size_t>(b.wing_a)], x[static_cast<std::size_t>(b.wing_b)],
                                       x[static_cast<std::size_t>(b.edge_a)], x[static_cast<std::size_t>(b.edge_b)]) -
                        b.rest_angle_rad);
  }
}
}  // namespace eti::sim::detail
