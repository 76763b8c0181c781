// Quintic spline kernel (Schoenberg's M6; Morris 1996, Price 2012): support 3h.
//   f(q) = (3 − q)⁵ − 6 (2 − q)⁵ + 15 (1 − q)⁵   (0 ≤ q < 1)
//        = (3 − q)⁵ − 6 (2 − q)⁵                 (1 ≤ q < 2)
//        = (3 − q)⁵                              (2 ≤ q < 3)
//        = 0                                     (q ≥ 3)
//   σ_1 = 1/120, σ_2 = 7/(478π), σ_3 = 1/(120π)
// For q < 1 the first piece is the polynomial 66 − 60 q² + 30 q⁴ − 10 q⁵, whose f'/q is
// −120 + 120 q² − 50 q³: no cancellation and no 1/q near q = 0.
#pragma once

#include <numbers>

#include "sphark/kernels/radial_kernel.hpp"

namespace sphark {

template <int D>
struct QuinticSpline : RadialKernel<QuinticSpline<D>, D> {
  using RadialKernel<QuinticSpline<D>, D>::RadialKernel;
  static constexpr const char* name = "quintic_spline";
  static constexpr double support = 3.0;

  static constexpr double sigma() {
    if constexpr (D == 1) return 1.0 / 120.0;
    else if constexpr (D == 2) return 7.0 / (478.0 * std::numbers::pi);
    else return 1.0 / (120.0 * std::numbers::pi);
  }

  static constexpr double pow4(double s) { return (s * s) * (s * s); }
  static constexpr double pow5(double s) { return pow4(s) * s; }

  static constexpr double shape(double q) {
    if (q < 1.0) return 66.0 + q * q * (-60.0 + q * q * (30.0 - 10.0 * q));
    if (q < 2.0) return pow5(3.0 - q) - 6.0 * pow5(2.0 - q);
    if (q < 3.0) return pow5(3.0 - q);
    return 0.0;
  }

  // f'(q)/q.
  static constexpr double shape_gradient_over_q(double q) {
    if (q < 1.0) return -120.0 + q * q * (120.0 - 50.0 * q);
    if (q < 2.0) return (-5.0 * pow4(3.0 - q) + 30.0 * pow4(2.0 - q)) / q;
    if (q < 3.0) return -5.0 * pow4(3.0 - q) / q;
    return 0.0;
  }

  // Branch-free: the inner polynomial blended with the outer pieces, (2 − q)⁴ switched off by
  // the blend beyond q = 2; 1/q = h · inv_r. The loop's q ≤ 3 (radial_kernel.hpp).
  SPHARK_ALWAYS_INLINE static double loop_gradient_over_q(double q, double h, double inv_r) {
    const double s3 = 3.0 - q, s2 = 2.0 - q;
    const double inner = static_cast<double>(q < 1.0), middle = static_cast<double>(q < 2.0);
    const double outer = (-5.0 * pow4(s3) + middle * (30.0 * pow4(s2))) * (h * inv_r);
    return inner * (-120.0 + q * q * (120.0 - 50.0 * q)) + (1.0 - inner) * outer;
  }
};

}  // namespace sphark
