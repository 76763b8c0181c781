// The kernels (kernels/): for every kernel and dimension, ∫ W dV = 1, ∇W equal to a finite
// difference of W in both the plain form and the form the pair loop evaluates, compact support,
// and continuity of W and W' where the pieces meet. A wrong σ_D, a wrong piece or a gradient
// that is not W's fails here.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <type_traits>

#include "sphark/kernels/kernels.hpp"

using namespace sphark;

namespace {

// ∫ W dV by composite Simpson in the radial variable over [0, support·h]: the integrand is a
// polynomial on each piece [k h, (k + 1) h] and the breaks are grid nodes (n divisible by 6),
// so the error is Simpson's O(Δr⁴) on polynomials of degree ≤ 10: below 1e-12 at n = 6000.
template <class K>
double integral(double h) {
  constexpr int D = K::dimension;
  const K w(h);
  const int n = 6000;
  const double R = K::support * h, dr = R / n;
  auto f = [&](double r) {
    if constexpr (D == 1) return 2.0 * w.value(r);  // both sides of 0
    else if constexpr (D == 2) return 2.0 * std::numbers::pi * r * w.value(r);
    else return 4.0 * std::numbers::pi * r * r * w.value(r);
  };
  double s = f(0.0) + f(R);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4.0 : 2.0) * f(i * dr);
  return s * dr / 3.0;
}

// ∫ W dV in 2D as a Cartesian midpoint sum: an independent check of σ_2 that does not use the
// radial form (error O(Δx²) of the kernel's second derivative: 1e-6 at Δx = h/400).
template <class K>
double lattice_integral_2d(double h) {
  const K w(h);
  const int n = 400 * static_cast<int>(2 * K::support);
  const double L = K::support * h, dx = 2.0 * L / n;
  double s = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) s += w.value(std::hypot(-L + (i + 0.5) * dx, -L + (j + 0.5) * dx));
  return s * dx * dx;
}

template <class K>
void check_gradient() {
  constexpr int D = K::dimension;
  std::mt19937_64 rng(42 + D);
  const double h = 0.37;
  std::uniform_real_distribution<double> u(-1.05 * K::support * h, 1.05 * K::support * h);
  const K w(h);
  const std::string name = std::string(K::name) + " D=" + std::to_string(D);
  for (int trial = 0; trial < 400; ++trial) {
    double r[D], r2 = 0.0;
    for (int d = 0; d < D; ++d) {
      r[d] = u(rng);
      r2 += r[d] * r[d];
    }
    const double rn = std::sqrt(r2);
    for (int d = 0; d < D; ++d) {
      // Central difference with step 1e-6 h: truncation ~ (1e-6)² relative, round-off
      // ~ 1e-16/1e-6 = 1e-10 relative to W/h; every kernel here is at least C² (the cubic spline
      // and the quintic at their breaks, the Wendland functions at the support), so the
      // difference quotient is valid everywhere.
      const double eps = 1e-6 * h;
      double rp2 = 0.0, rm2 = 0.0;
      for (int e = 0; e < D; ++e) {
        const double rp = r[e] + (e == d ? eps : 0.0), rm = r[e] - (e == d ? eps : 0.0);
        rp2 += rp * rp;
        rm2 += rm * rm;
      }
      const double fd = (w.value(std::sqrt(rp2)) - w.value(std::sqrt(rm2))) / (2.0 * eps);
      const double tol = 1e-7 * w.value(0.0) / h;
      BOOST_TEST(std::abs(fd - w.gradient_factor(rn) * r[d]) <= tol,
                 name << " r=" << rn / h << "h: finite difference " << fd << ", plain form " << w.gradient_factor(rn) * r[d]);
      // The pair loop's form, which it evaluates only inside the support (q ≤ support).
      if (rn > 0.0 && rn <= K::support * h) {
        const double loop = w.gradient_factor(rn * w.inv_h, 1.0 / rn) * r[d];
        BOOST_TEST(std::abs(fd - loop) <= tol, name << " r=" << rn / h << "h: finite difference " << fd << ", loop form " << loop);
      }
    }
  }
}

template <class K>
void check_support_and_continuity() {
  const std::string name = std::string(K::name) + " D=" + std::to_string(K::dimension);
  const K w(1.0);
  BOOST_TEST(w.value(K::support) == 0.0, name);
  BOOST_TEST(w.value(1.01 * K::support) == 0.0, name);
  BOOST_TEST(w.gradient_factor(K::support) == 0.0, name);
  BOOST_TEST(w.gradient_factor(1.2 * K::support) == 0.0, name);
  BOOST_TEST(std::abs(w.gradient_factor(K::support, 1.0 / K::support)) <= 1e-15, name);  // the loop's padding pairs
  // f and f'/q continuous where the pieces meet (integer q): both sides agree to ~1e-11 of
  // f(0) (a step of 1e-12 in q changes a C¹ function by ~1e-12 of its slope).
  for (double q = 1.0; q < K::support; q += 1.0) {
    BOOST_TEST(std::abs(K::shape(q - 1e-12) - K::shape(q)) < 1e-10 * K::shape(0.0), name << " f at q=" << q);
    BOOST_TEST(std::abs(K::shape_gradient_over_q(q - 1e-12) - K::shape_gradient_over_q(q)) <
                   1e-10 * std::abs(K::shape_gradient_over_q(0.5)),
               name << " f'/q at q=" << q);
  }
  // The loop form equals the plain one inside the support (up to round-off).
  for (double q = 1e-3; q < K::support; q += 0.0137) {
    const double plain = K::shape_gradient_over_q(q), loop = K::loop_gradient_over_q(q, 1.0, 1.0 / q);
    BOOST_TEST(std::abs(plain - loop) <= 1e-13 * std::abs(K::shape_gradient_over_q(0.5)), name << " q=" << q);
  }
}

template <int D, class F>
void for_each_kernel(F f) {
  for (const auto& k : kernel_kinds) with_kernel<D>(k.kind, [&](auto* p) { f(static_cast<std::remove_pointer_t<decltype(p)>*>(nullptr)); });
}

}  // namespace

BOOST_AUTO_TEST_SUITE(kernel)

BOOST_AUTO_TEST_CASE(normalised_in_1d_2d_3d) {
  auto check = [](auto* k) {
    using K = std::remove_pointer_t<decltype(k)>;
    for (double h : {0.01, 0.3, 2.0})
      BOOST_TEST(std::abs(integral<K>(h) - 1.0) < 1e-12, K::name << " D=" << K::dimension << " h=" << h);
  };
  for_each_kernel<1>(check);
  for_each_kernel<2>(check);
  for_each_kernel<3>(check);
  for_each_kernel<2>([](auto* k) {
    using K = std::remove_pointer_t<decltype(k)>;
    BOOST_TEST(std::abs(lattice_integral_2d<K>(0.5) - 1.0) < 1e-6, K::name);
  });
}

BOOST_AUTO_TEST_CASE(gradient_matches_finite_difference) {
  auto check = [](auto* k) { check_gradient<std::remove_pointer_t<decltype(k)>>(); };
  for_each_kernel<1>(check);
  for_each_kernel<2>(check);
  for_each_kernel<3>(check);
}

BOOST_AUTO_TEST_CASE(compact_support_and_continuity) {
  auto check = [](auto* k) { check_support_and_continuity<std::remove_pointer_t<decltype(k)>>(); };
  for_each_kernel<1>(check);
  for_each_kernel<2>(check);
  for_each_kernel<3>(check);
}

// The registry and the runtime kernel agree with the compile-time one.
BOOST_AUTO_TEST_CASE(runtime_kernel_is_the_compiled_one) {
  for (const auto& info : kernel_kinds) {
    const AnyKernel<2> any(info.kind, 0.7);
    with_kernel<2>(info.kind, [&](auto* p) {
      using K = std::remove_pointer_t<decltype(p)>;
      const K w(0.7);
      BOOST_TEST(info.name == std::string(K::name));
      BOOST_TEST(info.support == K::support);
      BOOST_TEST(any.support_radius() == K::support * 0.7);
      for (double r : {0.0, 0.3, 0.9, 1.3})
        if (r < any.support_radius()) {
          BOOST_TEST(any.value(r) == w.value(r));
          BOOST_TEST(any.gradient_factor(r) == w.gradient_factor(r));
        }
    });
  }
}

BOOST_AUTO_TEST_SUITE_END()
