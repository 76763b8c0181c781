// Cubic spline kernel, SPEC (6): W(r, h) = σ_d / h^d · f(q), q = |r|/h, support 2h.
//   f(q) = 1 − 3/2 q² + 3/4 q³   (0 ≤ q < 1)
//        = 1/4 (2 − q)³          (1 ≤ q < 2)
//        = 0                     (q ≥ 2)
//   σ_1 = 2/3, σ_2 = 10/(7π), σ_3 = 1/π
// The pair loop needs ∇_i W_ij = r_ij · (1/r) dW/dr; gradient_factor returns that (1/r) dW/dr,
// which is finite at r = 0 (the q < 1 branch has no 1/r), so a self pair contributes exactly 0.
#pragma once

#include <numbers>

namespace sphark {

template <int D>
struct CubicSpline {
  static_assert(D >= 1 && D <= 3, "dimension must be 1, 2 or 3");

  static constexpr double sigma() {
    if constexpr (D == 1) return 2.0 / 3.0;
    else if constexpr (D == 2) return 10.0 / (7.0 * std::numbers::pi);
    else return 1.0 / std::numbers::pi;
  }

  static constexpr double support = 2.0;  // in units of h

  explicit CubicSpline(double h_) : h(h_), inv_h(1.0 / h_) {
    double hd = 1.0;
    for (int d = 0; d < D; ++d) hd *= h_;
    w_norm = sigma() / hd;
    g_norm = w_norm * inv_h * inv_h;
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

  // (1/q) f'(q): −3 + 9/4 q for q < 1, −3/4 (2 − q)²/q for 1 ≤ q < 2, 0 beyond.
  static constexpr double shape_gradient_over_q(double q) {
    if (q < 1.0) return -3.0 + 2.25 * q;
    if (q < 2.0) {
      const double s = 2.0 - q;
      return -0.75 * s * s / q;
    }
    return 0.0;
  }

  // W(r, h) for |r| = r.
  double value(double r) const { return w_norm * shape(r * inv_h); }

  // (1/r) dW/dr, so that ∇_i W_ij = gradient_factor(r_ij) · r_ij.
  double gradient_factor(double r) const { return g_norm * shape_gradient_over_q(r * inv_h); }

  double h;
  double inv_h;
  double w_norm;  // σ_d / h^d
  double g_norm;  // σ_d / h^(d+2)
};

}  // namespace sphark
