// Wendland C4 kernel (Wendland 1995; normalisations as Dehnen & Aly 2012, Table 1): support
// 2h. With u = q/2 = r/(2h):
//   1D:       f(q) = (1 − u)⁵ (1 + 5u + 8u²),        σ_1 = (3/2)/2
//   2D, 3D:   f(q) = (1 − u)⁶ (1 + 6u + 35/3 u²),    σ_2 = (9/π)/4,  σ_3 = (495/(32π))/8
// f'(q)/q: −7/2 (1 − u)⁴ (1 + 2q) in 1D, −14/3 (1 − u)⁵ (1 + 5q/2) in 2D/3D — no 1/q.
#pragma once

#include <numbers>

#include "sphark/kernels/radial_kernel.hpp"

namespace sphark {

template <int D>
struct WendlandC4 : RadialKernel<WendlandC4<D>, D> {
  using RadialKernel<WendlandC4<D>, D>::RadialKernel;
  static constexpr const char* name = "wendland_c4";
  static constexpr double support = 2.0;

  static constexpr double sigma() {
    if constexpr (D == 1) return 3.0 / 4.0;
    else if constexpr (D == 2) return 9.0 / (4.0 * std::numbers::pi);
    else return 495.0 / (256.0 * std::numbers::pi);
  }

  static constexpr double shape(double q) {
    const double s = q < 2.0 ? 1.0 - 0.5 * q : 0.0;
    const double s2 = s * s;
    if constexpr (D == 1) return s2 * s2 * s * (1.0 + q * (2.5 + 2.0 * q));
    else return s2 * s2 * s2 * (1.0 + q * (3.0 + (35.0 / 12.0) * q));
  }

  static constexpr double shape_gradient_over_q(double q) {
    const double s = q < 2.0 ? 1.0 - 0.5 * q : 0.0;
    const double s2 = s * s;
    if constexpr (D == 1) return -3.5 * s2 * s2 * (1.0 + 2.0 * q);
    else return (-14.0 / 3.0) * s2 * s2 * s * (1.0 + 2.5 * q);
  }

  // The same for the loop's q ≤ 2 (radial_kernel.hpp): the polynomial needs no blend.
  SPHARK_ALWAYS_INLINE static double loop_gradient_over_q(double q, double, double) {
    const double s = 1.0 - 0.5 * q;
    const double s2 = s * s;
    if constexpr (D == 1) return -3.5 * s2 * s2 * (1.0 + 2.0 * q);
    else return (-14.0 / 3.0) * s2 * s2 * s * (1.0 + 2.5 * q);
  }
};

}  // namespace sphark
