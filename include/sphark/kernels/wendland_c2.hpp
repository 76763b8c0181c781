// Wendland C2 kernel (Wendland 1995; normalisations as Dehnen & Aly 2012, Table 1): support
// 2h. With u = q/2 = r/(2h):
//   1D:       f(q) = (1 − u)³ (1 + 3u),   σ_1 = (5/4)/2
//   2D, 3D:   f(q) = (1 − u)⁴ (1 + 4u),   σ_2 = (7/π)/4,  σ_3 = (21/(2π))/8
// (Dehnen & Aly's constants are for W = C/H^D ψ(r/H) with H = 2h the support radius.)
// f'(q)/q is a polynomial: −3 (1 − u)² in 1D, −5 (1 − u)³ in 2D/3D — no 1/q.
#pragma once

#include <numbers>

#include "sphark/kernels/radial_kernel.hpp"

namespace sphark {

template <int D>
struct WendlandC2 : RadialKernel<WendlandC2<D>, D> {
  using RadialKernel<WendlandC2<D>, D>::RadialKernel;
  static constexpr const char* name = "wendland_c2";
  static constexpr double support = 2.0;

  static constexpr double sigma() {
    if constexpr (D == 1) return 5.0 / 8.0;
    else if constexpr (D == 2) return 7.0 / (4.0 * std::numbers::pi);
    else return 21.0 / (16.0 * std::numbers::pi);
  }

  static constexpr double shape(double q) {
    const double s = q < 2.0 ? 1.0 - 0.5 * q : 0.0;
    if constexpr (D == 1) return s * s * s * (1.0 + 1.5 * q);
    else return (s * s) * (s * s) * (1.0 + 2.0 * q);
  }

  static constexpr double shape_gradient_over_q(double q) {
    const double s = q < 2.0 ? 1.0 - 0.5 * q : 0.0;
    if constexpr (D == 1) return -3.0 * s * s;
    else return -5.0 * s * s * s;
  }

  // The same for the loop's q ≤ 2 (radial_kernel.hpp): the polynomial needs no blend.
  SPHARK_ALWAYS_INLINE static double loop_gradient_over_q(double q, double, double) {
    const double s = 1.0 - 0.5 * q;
    if constexpr (D == 1) return -3.0 * s * s;
    else return -5.0 * s * s * s;
  }
};

}  // namespace sphark
