// Wendland C6 kernel (Wendland 1995; normalisations as Dehnen & Aly 2012, Table 1): support
// 2h, for large neighbour numbers (Dehnen & Aly recommend it above ~300 neighbours in 3D).
// With u = q/2 = r/(2h):
//   1D:       f(q) = (1 − u)⁷ (1 + 7u + 19u² + 21u³),    σ_1 = (55/32)/2
//   2D, 3D:   f(q) = (1 − u)⁸ (1 + 8u + 25u² + 32u³),    σ_2 = (78/(7π))/4,  σ_3 = (1365/(64π))/8
// f'(q)/q: −3/2 (1 − u)⁶ (3 + 9q + 35/4 q²) in 1D, −11/2 (1 − u)⁷ (1 + 7/2 q + 4q²) in 2D/3D.
#pragma once

#include <numbers>

#include "sphark/kernels/radial_kernel.hpp"

namespace sphark {

template <int D>
struct WendlandC6 : RadialKernel<WendlandC6<D>, D> {
  using RadialKernel<WendlandC6<D>, D>::RadialKernel;
  static constexpr const char* name = "wendland_c6";
  static constexpr double support = 2.0;

  static constexpr double sigma() {
    if constexpr (D == 1) return 55.0 / 64.0;
    else if constexpr (D == 2) return 78.0 / (28.0 * std::numbers::pi);
    else return 1365.0 / (512.0 * std::numbers::pi);
  }

  static constexpr double shape(double q) {
    const double s = q < 2.0 ? 1.0 - 0.5 * q : 0.0;
    const double s2 = s * s, s4 = s2 * s2;
    if constexpr (D == 1) return s4 * s2 * s * (1.0 + q * (3.5 + q * (4.75 + 2.625 * q)));
    else return s4 * s4 * (1.0 + q * (4.0 + q * (6.25 + 4.0 * q)));
  }

  static constexpr double shape_gradient_over_q(double q) {
    const double s = q < 2.0 ? 1.0 - 0.5 * q : 0.0;
    const double s2 = s * s, s4 = s2 * s2;
    if constexpr (D == 1) return -1.5 * s4 * s2 * (3.0 + q * (9.0 + 8.75 * q));
    else return -5.5 * s4 * s2 * s * (1.0 + q * (3.5 + 4.0 * q));
  }

  // The same for the loop's q ≤ 2 (radial_kernel.hpp): the polynomial needs no blend.
  SPHARK_ALWAYS_INLINE static double loop_gradient_over_q(double q, double, double) {
    const double s = 1.0 - 0.5 * q;
    const double s2 = s * s, s4 = s2 * s2;
    if constexpr (D == 1) return -1.5 * s4 * s2 * (3.0 + q * (9.0 + 8.75 * q));
    else return -5.5 * s4 * s2 * s * (1.0 + q * (3.5 + 4.0 * q));
  }
};

}  // namespace sphark
