// Cubic spline (6): normalisation ∫W dV = 1 in 1D, 2D and 3D, and ∇W against a finite
// difference of W.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <numbers>
#include <random>

#include "sphark/kernels/kernels.hpp"

using namespace sphark;

namespace {

// ∫ W dV by composite Simpson in the radial variable over [0, 2h]: the integrand is a
// piecewise polynomial with a break at r = h, which is a grid node (n even), so the only
// error is Simpson's O(Δr⁴) on a degree-5 polynomial: far below 1e-6 at n = 2000.
template <int D>
double integral(double h) {
  const CubicSpline<D> w(h);
  const int n = 2000;
  const double dr = 2.0 * h / n;
  auto f = [&](double r) {
    if constexpr (D == 1) return 2.0 * w.value(r);  // both sides of 0
    else if constexpr (D == 2) return 2.0 * std::numbers::pi * r * w.value(r);
    else return 4.0 * std::numbers::pi * r * r * w.value(r);
  };
  double s = f(0.0) + f(2.0 * h);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4.0 : 2.0) * f(i * dr);
  return s * dr / 3.0;
}

// ∫ W dV as a Cartesian midpoint sum in 2D: an independent check of σ_2 that does not
// use the radial form (error O(Δx²): 1e-6 needs Δx ≈ h/400).
double lattice_integral_2d(double h) {
  const CubicSpline<2> w(h);
  const int n = 1600;
  const double dx = 4.0 * h / n;
  double s = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = -2.0 * h + (i + 0.5) * dx, y = -2.0 * h + (j + 0.5) * dx;
      s += w.value(std::hypot(x, y));
    }
  return s * dx * dx;
}

template <int D>
void check_gradient() {
  std::mt19937_64 rng(42 + D);
  std::uniform_real_distribution<double> u(-2.1, 2.1);
  const double h = 0.37;
  const CubicSpline<D> w(h);
  for (int trial = 0; trial < 200; ++trial) {
    double r[D], r2 = 0.0;
    for (int d = 0; d < D; ++d) {
      r[d] = u(rng) * h;
      r2 += r[d] * r[d];
    }
    const double rn = std::sqrt(r2);
    for (int d = 0; d < D; ++d) {
      // Central difference with step 1e-6 h: truncation ~ (1e-6)² relative, round-off
      // ~ 1e-16/1e-6 = 1e-10 relative to W/h; the kernel is C² so the FD is valid everywhere.
      const double eps = 1e-6 * h;
      double rp2 = 0.0, rm2 = 0.0;
      for (int e = 0; e < D; ++e) {
        const double rp = r[e] + (e == d ? eps : 0.0), rm = r[e] - (e == d ? eps : 0.0);
        rp2 += rp * rp;
        rm2 += rm * rm;
      }
      const double fd = (w.value(std::sqrt(rp2)) - w.value(std::sqrt(rm2))) / (2.0 * eps);
      const double analytic = w.gradient_factor(rn) * r[d];
      BOOST_TEST(std::abs(fd - analytic) <= 1e-7 * w.value(0.0) / h, "D=" << D << " r=" << rn / h << "h: fd " << fd
                                                                        << " analytic " << analytic);
    }
  }
}

}  // namespace

BOOST_AUTO_TEST_SUITE(kernel)

BOOST_AUTO_TEST_CASE(normalised_in_1d_2d_3d) {
  for (double h : {0.01, 0.3, 2.0}) {
    BOOST_TEST(std::abs(integral<1>(h) - 1.0) < 1e-6);
    BOOST_TEST(std::abs(integral<2>(h) - 1.0) < 1e-6);
    BOOST_TEST(std::abs(integral<3>(h) - 1.0) < 1e-6);
  }
  BOOST_TEST(std::abs(lattice_integral_2d(0.5) - 1.0) < 1e-6);
}

BOOST_AUTO_TEST_CASE(compact_support_and_continuity) {
  const CubicSpline<2> w(1.0);
  BOOST_TEST(w.value(2.0) == 0.0);
  BOOST_TEST(w.value(2.5) == 0.0);
  BOOST_TEST(w.gradient_factor(2.0) == 0.0);
  // f and f' are continuous at q = 1: both branches give f(1) = 1/4, f'(1) = −3/4.
  BOOST_TEST(std::abs(CubicSpline<1>::shape(1.0 - 1e-12) - CubicSpline<1>::shape(1.0)) < 1e-11);
  BOOST_TEST(std::abs(CubicSpline<1>::shape_gradient_over_q(1.0 - 1e-12) -
                      CubicSpline<1>::shape_gradient_over_q(1.0)) < 1e-11);
}

BOOST_AUTO_TEST_CASE(gradient_matches_finite_difference) {
  check_gradient<1>();
  check_gradient<2>();
  check_gradient<3>();
}

BOOST_AUTO_TEST_SUITE_END()
