#pragma once
// The rational part of Cephes' atan for |x| <= 0.66 (a 4/5 rational approximation): atan(x) ~ x + x z P(z) / Q(z),
// z = x^2. A template so that the scalar fast_atan2 and the vector lanes of bending_lanes.hpp run the very same
// operations (T = double, or a GCC vector of doubles).
namespace eti::sim::detail {
template <class T>
[[gnu::always_inline]] inline T atan_rational(T x) {
  const T z = x * x;
  const T p = (((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z -
               1.228866684490136173410e2) *
                  z -
              6.485021904942025371773e1;
  const T q = ((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z + 4.328810604912902668951e2) * z +
               4.853903996359136964868e2) *
                  z +
              1.945506571482613964425e2;
  return x + x * z * p / q;
}
}  // namespace eti::sim::detail
