#pragma once
// Bending rows N at a time (N = 2 or 4), one per lane of a double vector (GCC vector extensions; without AVX a
// 4-lane vector is two SSE2 halves: the same IEEE operations as the scalar code, no fused multiply-add). Bending is
// latency-bound (a square root, three divisions and atan2 in one dependent chain per row), so rows that share no
// movable particle run side by side. They give exactly the bits of projecting them one after the other with the
// scalar project_bending: every expression below mirrors one there, operation for operation, in the same order.
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "eti/sim/model.hpp"
#include "fast_atan.hpp"
#include "gauss_seidel.hpp"

// Inline helpers for one translation unit (gauss_seidel.cpp, built with -Wno-psabi: GCC's note that 32-byte vector
// arguments change the ABI without AVX cannot matter inside one translation unit).

namespace eti::sim::detail::lanes {
template <int N>
struct Types;
template <>
struct Types<2> {
  typedef double Double __attribute__((vector_size(16)));
};
template <>
struct Types<4> {
  typedef double Double __attribute__((vector_size(32)));
};

template <int N>
struct Rows {
  using Double = typename Types<N>::Double;
  using Mask = decltype(Double{} < Double{});  // lanes of all ones (true) or zeros
  struct Vec3 {
    Double x, y, z;
  };

  [[gnu::always_inline]] static Vec3 sub(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  [[gnu::always_inline]] static Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
  }
  [[gnu::always_inline]] static Double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
  [[gnu::always_inline]] static Double squared_norm(const Vec3& a) { return a.x * a.x + a.y * a.y + a.z * a.z; }
  [[gnu::always_inline]] static Double splat(double v) {
    Double r;
    for (int l = 0; l < N; ++l) r[l] = v;
    return r;
  }
  [[gnu::always_inline]] static Double select(Mask m, Double yes, Double no) { return m ? yes : no; }
  [[gnu::always_inline]] static Double lane_sqrt(Double v) {
    for (int l = 0; l < N; ++l) v[l] = std::sqrt(v[l]);
    return v;
  }
  [[gnu::always_inline]] static Double lane_abs(Double v) {
    for (int l = 0; l < N; ++l) v[l] = std::abs(v[l]);
    return v;
  }
  template <class Field>
  [[gnu::always_inline]] static Double gather(const std::array<const PackedBending*, N>& rows, Field field) {
    Double r;
    for (int l = 0; l < N; ++l) r[l] = static_cast<double>(rows[l]->*field);
    return r;
  }

  /// The positions of each row's particle `index` (a member pointer), lane by lane. (No lambdas in this file: a
  /// lambda's body is compiled apart, without the AVX2 of its caller.)
  template <class Row>
  [[gnu::always_inline]] static Vec3 points(const std::array<const Row*, N>& rows, std::int32_t Row::*index,
                                            const Eigen::Vector3d* x) {
    Vec3 v;
    for (int l = 0; l < N; ++l) {
      const Eigen::Vector3d& point = x[rows[l]->*index];
      v.x[l] = point.x();
      v.y[l] = point.y();
      v.z[l] = point.z();
    }
    return v;
  }

  /// p[i] += scale * lane `l` of `direction`, for a movable particle (inverse mass w > 0).
  [[gnu::always_inline]] static void move(Eigen::Vector3d* p, std::int32_t i, double w, double scale,
                                          const Vec3& direction, int l) {
    if (w > 0.0) p[i] += Eigen::Vector3d(scale * direction.x[l], scale * direction.y[l], scale * direction.z[l]);
  }

  /// fast_atan2 (gauss_seidel.cpp) lane by lane: the ratio min / max is the one the scalar branch divides; it never
  /// exceeds 1, so of atan_nonnegative's two reductions only the one above 0.66 can apply.
  [[gnu::always_inline]] static Double atan2(Double y, Double x) {
    constexpr double pi = std::numbers::pi;
    const Double ay = lane_abs(y);
    const Double ax = lane_abs(x);
    const Mask x_major = ax >= ay;
    Double t = select(x_major, ay, ax) / select(x_major, ax, ay);
    const Mask reduced = t > splat(0.66);
    const Double base = select(reduced, splat(0.25 * pi), splat(0.0));
    t = select(reduced, (t - 1.0) / (t + 1.0), t);
    const Double atan_t = base + atan_rational(t);
    Double angle = select(x_major, atan_t, splat(0.5 * pi) - atan_t);
    angle = select(x < splat(0.0), splat(pi) - angle, angle);
    angle = select(y < splat(0.0), -angle, angle);
    const Mask origin = ~(ax > splat(0.0)) & ~(ay > splat(0.0));
    return select(origin, splat(0.0), angle);
  }

  /// dihedral_angle (constraints.cpp) of N bending constraints at positions x, operation for operation.
  [[gnu::always_inline]] static Double dihedral_angles(const std::array<const BendingConstraint*, N>& rows,
                                                       const Eigen::Vector3d* x) {
    const Vec3 wing_a = points(rows, &BendingConstraint::wing_a, x);
    const Vec3 wing_b = points(rows, &BendingConstraint::wing_b, x);
    const Vec3 edge_a = points(rows, &BendingConstraint::edge_a, x);
    const Vec3 edge_b = points(rows, &BendingConstraint::edge_b, x);
    const Vec3 e = sub(edge_b, edge_a);
    const Double e_length = lane_sqrt(squared_norm(e));
    const Vec3 n1 = cross(sub(wing_a, edge_a), sub(wing_a, edge_b));
    const Vec3 n2 = cross(sub(wing_b, edge_b), sub(wing_b, edge_a));
    const Mask degenerate =
        (e_length < splat(1e-12)) | (squared_norm(n1) < splat(1e-24)) | (squared_norm(n2) < splat(1e-24));
    const Double inverse_e = 1.0 / e_length;
    return select(degenerate, splat(0.0), atan2(dot(cross(n1, n2), e) * inverse_e, dot(n1, n2)));
  }

  /// The N rows (no movable particle in common) as project_bending of each in turn.
  [[gnu::always_inline]] static void project(const std::array<const PackedBending*, N>& rows,
                                             const std::array<double*, N>& lambdas, Eigen::Vector3d* p,
                                             double inverse_h2) {
    const Vec3 x1 = points(rows, &PackedBending::i1, p);
    const Vec3 x2 = points(rows, &PackedBending::i2, p);
    const Vec3 x3 = points(rows, &PackedBending::i3, p);
    const Vec3 x4 = points(rows, &PackedBending::i4, p);
    const Vec3 e = sub(x4, x3);
    const Vec3 d13 = sub(x1, x3);
    const Vec3 d14 = sub(x1, x4);
    const Vec3 d23 = sub(x2, x3);
    const Vec3 d24 = sub(x2, x4);
    const Vec3 n1 = cross(d13, d14);
    const Vec3 n2 = cross(d24, d23);
    const Double e_sq = squared_norm(e);
    const Double n1_sq = squared_norm(n1);
    const Double n2_sq = squared_norm(n2);
    const Double tiny = splat(1e-24);
    const Mask usable = ~(e_sq < tiny) & ~(n1_sq < tiny) & ~(n2_sq < tiny);  // as the scalar test, NaN included
    const Double e_length = lane_sqrt(e_sq);
    const Double angle = atan2(dot(cross(n1, n2), e), dot(n1, n2) * e_length);
    const Double inverse_all = 1.0 / (e_length * n1_sq * n2_sq);
    const Double inverse_e = inverse_all * n1_sq * n2_sq;
    const Double inverse_n1 = inverse_all * e_length * n2_sq;
    const Double inverse_n2 = inverse_all * e_length * n1_sq;
    const Double c1 = -e_length * inverse_n1;
    const Double c2 = -e_length * inverse_n2;
    const Double s31 = -dot(d14, e) * inverse_e * inverse_n1;
    const Double s32 = -dot(d24, e) * inverse_e * inverse_n2;
    const Double s41 = dot(d13, e) * inverse_e * inverse_n1;
    const Double s42 = dot(d23, e) * inverse_e * inverse_n2;
    const Vec3 g3{s31 * n1.x + s32 * n2.x, s31 * n1.y + s32 * n2.y, s31 * n1.z + s32 * n2.z};
    const Vec3 g4{s41 * n1.x + s42 * n2.x, s41 * n1.y + s42 * n2.y, s41 * n1.z + s42 * n2.z};
    const Double w1 = gather(rows, &PackedBending::w1);
    const Double w2 = gather(rows, &PackedBending::w2);
    const Double w3 = gather(rows, &PackedBending::w3);
    const Double w4 = gather(rows, &PackedBending::w4);
    const Double weight = w1 * c1 * c1 * n1_sq + w2 * c2 * c2 * n2_sq + w3 * squared_norm(g3) + w4 * squared_norm(g4);
    const Mask applies = usable & ~(weight < splat(1e-30));
    // wrap_angle
    constexpr double pi = std::numbers::pi;
    Double c = angle - gather(rows, &PackedBending::rest_rad);
    c = select(c > splat(pi), c - 2.0 * pi, select(c <= splat(-pi), c + 2.0 * pi, c));
    // increment(): PBD -value c / weight, XPBD (-c - alpha~ lambda) / (weight + alpha~)
    const Mask pbd = gather(rows, &PackedBending::pbd) > splat(0.5);
    const Double value = gather(rows, &PackedBending::value);
    Double lambda;
    for (int l = 0; l < N; ++l) lambda[l] = *lambdas[l];
    const Double alpha_tilde = value * inverse_h2;
    const Double numerator = select(pbd, -value * c, -c - alpha_tilde * lambda);
    const Double denominator = select(pbd, weight, weight + alpha_tilde);
    const Double dl = numerator / denominator;
    for (int l = 0; l < N; ++l) {
      if (!applies[l]) continue;
      const PackedBending& bc = *rows[l];
      const double d = dl[l];
      *lambdas[l] += d;
      move(p, bc.i1, bc.w1, bc.w1 * d * c1[l], n1, l);
      move(p, bc.i2, bc.w2, bc.w2 * d * c2[l], n2, l);
      move(p, bc.i3, bc.w3, bc.w3 * d, g3, l);
      move(p, bc.i4, bc.w4, bc.w4 * d, g4, l);
    }
  }
};
}  // namespace eti::sim::detail::lanes
