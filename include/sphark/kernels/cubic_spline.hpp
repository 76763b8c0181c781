// Cubic spline kernel, SPEC (6) (the paper's; Monaghan's M4): support 2h.
//   f(q) = 1 − 3/2 q² + 3/4 q³   (0 ≤ q < 1)
//        = 1/4 (2 − q)³          (1 ≤ q < 2)
//        = 0                     (q ≥ 2)
//   σ_1 = 2/3, σ_2 = 10/(7π), σ_3 = 1/π
#pragma once

#include <numbers>

#include "sphark/kernels/radial_kernel.hpp"

namespace sphark {

template <int D>
struct CubicSpline : RadialKernel<CubicSpline<D>, D> {
  using RadialKernel<CubicSpline<D>, D>::RadialKernel;
  static constexpr const char* name = "cubic_spline";
  static constexpr double support = 2.0;

  static constexpr double sigma() {
    if constexpr (D == 1) return 2.0 / 3.0;
    else if constexpr (D == 2) return 10.0 / (7.0 * std::numbers::pi);
    else return 1.0 / std::numbers::pi;
  }

  // f(q) of (6).
  static constexpr double shape(double q) {
    if (q < 1.0) return 1.0 - 1.5 * q * q + 0.75 * q * q * q;
    if (q < 2.0) {
      const double s = 2.0 - q;
      return 0.25 * s * s * s;
    }
    return 0.0;
  }

  // f'(q)/q: −3 + 9/4 q for q < 1, −3/4 (2 − q)²/q for 1 ≤ q < 2, 0 beyond.
  static constexpr double shape_gradient_over_q(double q) {
    if (q < 1.0) return -3.0 + 2.25 * q;
    if (q < 2.0) {
      const double s = 2.0 - q;
      return -0.75 * s * s / q;
    }
    return 0.0;
  }

  // The same, branch-free: the two pieces blended by q < 1; 1/q = h · inv_r. Every pair the
  // loop sees has q ≤ 2, where the outer piece is exactly 0 at q = 2.
  SPHARK_ALWAYS_INLINE static double loop_gradient_over_q(double q, double h, double inv_r) {
    const double two_q = 2.0 - q;
    const double inner = static_cast<double>(q < 1.0);  // a blend, not a branch
    return inner * (-3.0 + 2.25 * q) + (1.0 - inner) * (-0.75 * two_q * two_q * h * inv_r);
  }
};

}  // namespace sphark
