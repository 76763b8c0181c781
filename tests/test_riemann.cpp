// Exact Riemann solver and L1 norms (analysis/riemann.hpp) against Toro's Tests 1–5
// (Tables 4.2/4.3), the problem of SPEC §3, the Rankine–Hugoniot conditions and §4.6 vacua.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphark/analysis/riemann.hpp"

using sphark::analysis::l1_errors;
using sphark::analysis::PrimitiveState;
using sphark::analysis::RiemannSolution;
using sphark::analysis::solve_riemann;
using sphark::analysis::WaveKind;

namespace {

// A published figure `ref` printed with last digit of weight `unit` is reproduced if it
// agrees to 5 significant digits (relative 5e-5) or to its printed rounding (half a unit).
void check_published(double value, double ref, double unit, const std::string& what) {
  const double err = std::abs(value - ref);
  BOOST_TEST_INFO(what << ": computed " << value << ", published " << ref);
  BOOST_TEST((err <= 5e-5 * std::abs(ref) || err <= 0.5 * unit * (1.0 + 1e-9)));
}

struct Published {
  const char* name;
  PrimitiveState left, right;
  double p_star, p_unit, u_star, u_unit, rho_l, rho_l_unit, rho_r, rho_r_unit;
};

// Toro Table 4.1 (data) and Table 4.2/4.3 (exact star values), γ = 1.4.
const Published toro_tests[] = {
    {"Test 1", {1.0, 0.0, 1.0}, {0.125, 0.0, 0.1},  //
     0.30313, 1e-5, 0.92745, 1e-5, 0.42632, 1e-5, 0.26557, 1e-5},
    {"Test 2", {1.0, -2.0, 0.4}, {1.0, 2.0, 0.4},  //
     0.00189, 1e-5, 0.0, 1e-5, 0.02185, 1e-5, 0.02185, 1e-5},
    {"Test 3", {1.0, 0.0, 1000.0}, {1.0, 0.0, 0.01},  //
     460.894, 1e-3, 19.5975, 1e-4, 0.57506, 1e-5, 5.99924, 1e-5},
    {"Test 4", {1.0, 0.0, 0.01}, {1.0, 0.0, 100.0},  //
     46.0950, 1e-4, -6.19633, 1e-5, 5.99242, 1e-5, 0.57511, 1e-5},
    {"Test 5", {5.99924, 19.5975, 460.894}, {5.99242, -6.19633, 46.0950},  //
     1691.64, 1e-2, 8.68975, 1e-5, 14.2823, 1e-4, 31.0426, 1e-4},
};

// SPEC §3: ρ 1/1, p 1/0.1, u 0/0, γ = 5/3.
RiemannSolution spec_problem() {
  return solve_riemann({1.0, 0.0, 1.0}, {1.0, 0.0, 0.1}, 5.0 / 3.0);
}

double sound_speed(const PrimitiveState& s, double gamma) {
  return std::sqrt(gamma * s.pressure / s.density);
}

// Mass, momentum and energy fluxes across a shock of speed S, in the shock frame.
void check_rankine_hugoniot(const RiemannSolution& sol, double shock_speed,
                            const std::string& what) {
  const double gamma = sol.gamma, d = 1e-9;
  const PrimitiveState a = sol.sample(shock_speed - d), b = sol.sample(shock_speed + d);
  BOOST_TEST_INFO(what);
  BOOST_TEST(std::abs(a.pressure - b.pressure) > 1e-3 * b.pressure);  // really a jump
  const double wa = a.velocity - shock_speed, wb = b.velocity - shock_speed;
  const double mass_a = a.density * wa, mass_b = b.density * wb;
  const double mom_a = a.density * wa * wa + a.pressure, mom_b = b.density * wb * wb + b.pressure;
  auto energy = [gamma](const PrimitiveState& s, double w) {
    return s.density * w * (gamma / (gamma - 1.0) * s.pressure / s.density + 0.5 * w * w);
  };
  const double en_a = energy(a, wa), en_b = energy(b, wb);
  BOOST_TEST_INFO(what);
  BOOST_TEST(std::abs(mass_a - mass_b) <= 1e-10 * std::abs(mass_b));
  BOOST_TEST_INFO(what);
  BOOST_TEST(std::abs(mom_a - mom_b) <= 1e-10 * std::abs(mom_b));
  BOOST_TEST_INFO(what);
  BOOST_TEST(std::abs(en_a - en_b) <= 1e-10 * std::abs(en_b));
}

bool message_has(const std::invalid_argument& e, const std::string& word) {
  return std::string(e.what()).find(word) != std::string::npos;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(riemann)

BOOST_AUTO_TEST_CASE(toro_tests_1_to_5) {
  for (const auto& t : toro_tests) {
    const auto sol = solve_riemann(t.left, t.right, 1.4);
    BOOST_TEST_INFO(t.name);
    BOOST_TEST(!sol.vacuum_generated);
    check_published(sol.p_star, t.p_star, t.p_unit, std::string(t.name) + " p*");
    check_published(sol.u_star, t.u_star, t.u_unit, std::string(t.name) + " u*");
    check_published(sol.rho_star_left, t.rho_l, t.rho_l_unit, std::string(t.name) + " rho*L");
    check_published(sol.rho_star_right, t.rho_r, t.rho_r_unit, std::string(t.name) + " rho*R");
  }
  // Wave pattern: Sod = rarefaction + shock, Test 2 = two rarefactions, Test 5 = two shocks.
  const auto t1 = solve_riemann(toro_tests[0].left, toro_tests[0].right, 1.4);
  BOOST_TEST((t1.left_wave == WaveKind::rarefaction && t1.right_wave == WaveKind::shock));
  const auto t2 = solve_riemann(toro_tests[1].left, toro_tests[1].right, 1.4);
  BOOST_TEST((t2.left_wave == WaveKind::rarefaction && t2.right_wave == WaveKind::rarefaction));
  BOOST_TEST(std::abs(t2.u_star) <= 1e-14);  // symmetric data
  const auto t5 = solve_riemann(toro_tests[4].left, toro_tests[4].right, 1.4);
  BOOST_TEST((t5.left_wave == WaveKind::shock && t5.right_wave == WaveKind::shock));
}

BOOST_AUTO_TEST_CASE(spec_problem_star_values) {
  const auto s = spec_problem();
  BOOST_TEST(!s.vacuum_generated);
  BOOST_TEST((s.left_wave == WaveKind::rarefaction && s.right_wave == WaveKind::shock));
  check_published(s.p_star, 0.51123, 1e-5, "p*");
  check_published(s.u_star, 0.48634, 1e-5, "u*");
  check_published(s.rho_star_left, 0.66861, 1e-5, "rho*L");
  check_published(s.rho_star_right, 2.35388, 1e-5, "rho*R");
  check_published(s.right_head_speed, 0.84556, 1e-5, "shock speed");
  BOOST_TEST(s.right_tail_speed == s.right_head_speed);
  check_published(s.left_head_speed, -1.29099, 1e-5, "rarefaction head");
  BOOST_TEST(s.contact_speed == s.u_star);
  // SPEC §3 positions at t = 0.3 (4 digits).
  check_published(0.3 * s.left_head_speed, -0.3873, 1e-4, "head at t = 0.3");
  check_published(0.3 * s.contact_speed, 0.1459, 1e-4, "contact at t = 0.3");
  check_published(0.3 * s.right_head_speed, 0.2537, 1e-4, "shock at t = 0.3");
}

BOOST_AUTO_TEST_CASE(rankine_hugoniot_on_shocks) {
  const auto s = spec_problem();
  check_rankine_hugoniot(s, s.right_head_speed, "SPEC right shock");
  const auto t5 = solve_riemann(toro_tests[4].left, toro_tests[4].right, 1.4);
  check_rankine_hugoniot(t5, t5.left_head_speed, "Test 5 left shock");
  check_rankine_hugoniot(t5, t5.right_head_speed, "Test 5 right shock");
  const auto t4 = solve_riemann(toro_tests[3].left, toro_tests[3].right, 1.4);
  check_rankine_hugoniot(t4, t4.left_head_speed, "Test 4 left shock");
  // Star pressure and velocity are continuous across the contact.
  const auto a = s.sample(s.contact_speed - 1e-9), b = s.sample(s.contact_speed + 1e-9);
  BOOST_TEST(a.pressure == b.pressure);
  BOOST_TEST(a.velocity == b.velocity);
  BOOST_TEST(a.density == s.rho_star_left);
  BOOST_TEST(b.density == s.rho_star_right);
}

BOOST_AUTO_TEST_CASE(sampling_far_field_and_fan) {
  for (const auto& t : toro_tests) {
    const auto sol = solve_riemann(t.left, t.right, 1.4);
    const auto far_l = sol.sample(-1e3), far_r = sol.sample(1e3);
    BOOST_TEST_INFO(t.name);
    BOOST_TEST((far_l.density == t.left.density && far_l.velocity == t.left.velocity &&
                far_l.pressure == t.left.pressure));
    BOOST_TEST_INFO(t.name);
    BOOST_TEST((far_r.density == t.right.density && far_r.velocity == t.right.velocity &&
                far_r.pressure == t.right.pressure));
  }
  // Left fan of the SPEC problem: u + 2c/(γ−1) = u_L + 2c_L/(γ−1) throughout, the entropy
  // p/ρ^γ is constant, and the fan joins the left and star states continuously.
  const auto s = spec_problem();
  const double g = s.gamma;
  const double invariant = s.left.velocity + 2.0 * sound_speed(s.left, g) / (g - 1.0);
  const double entropy = s.left.pressure / std::pow(s.left.density, g);
  for (int i = 1; i < 100; ++i) {
    const double xi = s.left_head_speed + (s.left_tail_speed - s.left_head_speed) * i / 100.0;
    const auto w = s.sample(xi);
    BOOST_TEST(std::abs(w.velocity + 2.0 * sound_speed(w, g) / (g - 1.0) - invariant) <=
               1e-12 * invariant);
    BOOST_TEST(std::abs(w.pressure / std::pow(w.density, g) - entropy) <= 1e-12 * entropy);
    BOOST_TEST(w.density < s.left.density);
    BOOST_TEST(w.density > s.rho_star_left);
  }
  const double d = 1e-10;
  const auto head = s.sample(s.left_head_speed + d), tail = s.sample(s.left_tail_speed - d);
  BOOST_TEST(std::abs(head.density - s.left.density) <= 1e-8);
  BOOST_TEST(std::abs(tail.density - s.rho_star_left) <= 1e-8);
  BOOST_TEST(std::abs(tail.velocity - s.u_star) <= 1e-8);
  BOOST_TEST(std::abs(tail.pressure - s.p_star) <= 1e-8);
  // Right fan (Test 2): invariant u − 2c/(γ−1) constant.
  const auto t2 = solve_riemann(toro_tests[1].left, toro_tests[1].right, 1.4);
  const double right_invariant = t2.right.velocity - 2.0 * sound_speed(t2.right, 1.4) / 0.4;
  for (int i = 1; i < 100; ++i) {
    const double xi = t2.right_tail_speed + (t2.right_head_speed - t2.right_tail_speed) * i / 100.0;
    const auto w = t2.sample(xi);
    BOOST_TEST(std::abs(w.velocity - 2.0 * sound_speed(w, 1.4) / 0.4 - right_invariant) <=
               1e-12 * std::abs(right_invariant));
  }
  BOOST_TEST(std::isnan(s.sample(std::nan("")).density));
}

BOOST_AUTO_TEST_CASE(vacuum_generation) {
  const auto s = solve_riemann({1.0, -5.0, 0.1}, {1.0, 5.0, 0.1}, 1.4);
  BOOST_TEST(s.vacuum_generated);
  BOOST_TEST((!s.left_vacuum && !s.right_vacuum));
  BOOST_TEST(s.p_star == 0.0);
  BOOST_TEST(std::isnan(s.u_star));
  const auto mid = s.sample(0.0);
  BOOST_TEST(mid.density == 0.0);
  BOOST_TEST(mid.pressure == 0.0);
  const double c = std::sqrt(1.4 * 0.1);
  BOOST_TEST(std::abs(s.left_tail_speed - (-5.0 + 5.0 * c)) <= 1e-14);
  BOOST_TEST(std::abs(s.right_tail_speed - (5.0 - 5.0 * c)) <= 1e-14);
  BOOST_TEST(s.left_head_speed == -5.0 - c);
  // The fan density falls to 0 at the fronts.
  BOOST_TEST(s.sample(s.left_tail_speed - 1e-9).density <= 1e-20);
  BOOST_TEST(s.sample(s.left_tail_speed + 1e-9).density == 0.0);
  BOOST_TEST(s.sample(-100.0).density == 1.0);
  BOOST_TEST(s.sample(100.0).velocity == 5.0);
  // Exactly critical: Δu = 2(c_L + c_R)/(γ−1) also counts as a (zero-width) vacuum.
  // γ = 3, ρ = 3, p = 4: c = 2 and 2/(γ−1) = 1 exactly, so Δu = 4 is exactly critical.
  const auto crit = solve_riemann({3.0, -2.0, 4.0}, {3.0, 2.0, 4.0}, 3.0);
  BOOST_TEST(crit.vacuum_generated);
  BOOST_TEST((crit.left_tail_speed == 0.0 && crit.right_tail_speed == 0.0));
  // Just below critical: no vacuum, p* small and positive.
  const auto near = solve_riemann({1.0, -0.99 * 5.0 * c, 0.1}, {1.0, 0.99 * 5.0 * c, 0.1}, 1.4);
  BOOST_TEST(!near.vacuum_generated);
  BOOST_TEST((near.p_star > 0.0 && near.p_star < 1e-6));
  BOOST_TEST(std::abs(near.u_star) <= 1e-12);
}

BOOST_AUTO_TEST_CASE(vacuum_initial_states) {
  const double g = 1.4, c = std::sqrt(g);
  const auto r = solve_riemann({1.0, 0.5, 1.0}, {0.0, 0.0, 0.0}, g);
  BOOST_TEST((r.vacuum_generated && r.right_vacuum && !r.left_vacuum));
  BOOST_TEST(std::abs(r.left_tail_speed - (0.5 + 2.0 * c / (g - 1.0))) <= 1e-14);
  BOOST_TEST(r.left_head_speed == 0.5 - c);
  BOOST_TEST(std::isnan(r.right_head_speed));
  BOOST_TEST(r.sample(r.left_tail_speed + 1e-9).density == 0.0);
  BOOST_TEST(r.sample(r.left_tail_speed - 1e-3).density > 0.0);
  BOOST_TEST(r.sample(r.left_head_speed - 1e-9).density == 1.0);
  BOOST_TEST(r.sample(1e3).pressure == 0.0);

  const auto l = solve_riemann({0.0, 0.0, 0.0}, {1.0, -0.5, 1.0}, g);
  BOOST_TEST((l.vacuum_generated && l.left_vacuum && !l.right_vacuum));
  BOOST_TEST(std::abs(l.right_tail_speed - (-0.5 - 2.0 * c / (g - 1.0))) <= 1e-14);
  BOOST_TEST(l.right_head_speed == -0.5 + c);
  BOOST_TEST(l.sample(l.right_tail_speed - 1e-9).density == 0.0);
  BOOST_TEST(l.sample(l.right_tail_speed + 1e-3).density > 0.0);
  BOOST_TEST(l.sample(1e3).density == 1.0);

  const auto both = solve_riemann({0.0, 1.0, 0.0}, {0.0, -1.0, 0.0}, g);
  BOOST_TEST(both.vacuum_generated);
  BOOST_TEST(both.sample(0.0).density == 0.0);
}

BOOST_AUTO_TEST_CASE(other_gammas_and_cold_gas) {
  // Any γ > 1: the shock jump conditions hold (they need the exact p*, u*).
  for (double g : {1.0001, 1.1, 1.4, 5.0 / 3.0, 3.0, 10.0}) {
    const auto s = solve_riemann({1.0, 0.0, 1.0}, {0.125, 0.0, 0.1}, g);
    BOOST_TEST_INFO("gamma " << g);
    BOOST_TEST((s.p_star > 0.1 && s.p_star < 1.0));
    check_rankine_hugoniot(s, s.right_head_speed, "gamma " + std::to_string(g));
  }
  // Cold (p = 0) gases colliding: two strong shocks, ρ* = ρ (γ+1)/(γ−1).
  const auto cold = solve_riemann({1.0, 1.0, 0.0}, {1.0, -1.0, 0.0}, 1.4);
  BOOST_TEST(!cold.vacuum_generated);
  BOOST_TEST(std::abs(cold.u_star) <= 1e-14);
  BOOST_TEST(std::abs(cold.rho_star_left - 6.0) <= 1e-12);
  check_rankine_hugoniot(cold, cold.right_head_speed, "cold right shock");
  // A pressure ratio of 1e10 (Test 3 has 1e5).
  const auto strong = solve_riemann({1.0, 0.0, 1e10}, {1.0, 0.0, 1.0}, 1.4);
  check_rankine_hugoniot(strong, strong.right_head_speed, "pressure ratio 1e10");
}

BOOST_AUTO_TEST_CASE(invalid_input_throws) {
  const PrimitiveState ok{1.0, 0.0, 1.0};
  auto names = [](const std::string& word) {
    return [word](const std::invalid_argument& e) { return message_has(e, word); };
  };
  BOOST_CHECK_EXCEPTION(solve_riemann(ok, ok, 1.0), std::invalid_argument, names("gamma"));
  BOOST_CHECK_EXCEPTION(solve_riemann(ok, ok, 0.5), std::invalid_argument, names("gamma"));
  BOOST_CHECK_EXCEPTION(solve_riemann(ok, ok, std::nan("")), std::invalid_argument, names("gamma"));
  BOOST_CHECK_EXCEPTION(solve_riemann({-1.0, 0.0, 1.0}, ok, 1.4), std::invalid_argument,
                        names("left density"));
  BOOST_CHECK_EXCEPTION(solve_riemann(ok, {1.0, 0.0, -0.1}, 1.4), std::invalid_argument,
                        names("right pressure"));
  BOOST_CHECK_EXCEPTION(solve_riemann(ok, {std::nan(""), 0.0, 1.0}, 1.4), std::invalid_argument,
                        names("right density"));
  BOOST_CHECK_EXCEPTION(solve_riemann({1.0, std::nan(""), 1.0}, ok, 1.4), std::invalid_argument,
                        names("left velocity"));
  BOOST_CHECK_EXCEPTION(solve_riemann(ok, {1.0, 0.0, std::nan("")}, 1.4), std::invalid_argument,
                        names("right pressure"));
  BOOST_CHECK_EXCEPTION(solve_riemann({0.0, 0.0, 1.0}, ok, 1.4), std::invalid_argument,
                        names("left pressure"));
  const auto s = spec_problem();
  const std::vector<double> a{0.0, 1.0}, b{0.0};
  BOOST_CHECK_THROW(l1_errors(s, 0.0, 0.3, a, a, a, b, -1.0, 1.0), std::invalid_argument);
  BOOST_CHECK_THROW(l1_errors(s, 0.0, -0.3, a, a, a, a, -1.0, 1.0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(l1_errors_against_exact) {
  const auto s = spec_problem();
  const double x0 = 0.0, t = 0.3;
  const std::size_t n = 2001;
  std::vector<double> x(n), rho(n), p(n), u(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = -1.0 + 2.0 * static_cast<double>(i) / static_cast<double>(n - 1);
    const auto w = s.sample((x[i] - x0) / t);
    rho[i] = w.density;
    p[i] = w.pressure;
    u[i] = w.velocity;
  }
  const auto exact = l1_errors(s, x0, t, x, rho, p, u, -1.0, 1.0);
  BOOST_TEST(exact.count == n);
  BOOST_TEST(exact.density <= 1e-15);
  BOOST_TEST(exact.pressure <= 1e-15);
  BOOST_TEST(exact.velocity <= 1e-15);

  // Perturb: inside the window [-0.5, 0.5] by ±0.01, ±0.02 alternately (mean |δ| 0.015 for
  // density, twice that for pressure, thrice for velocity); outside by 1e3, which must not count.
  std::size_t inside = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (x[i] >= -0.5 && x[i] <= 0.5) {
      const double delta = (inside % 2 == 0 ? 0.01 : -0.02);
      rho[i] += delta;
      p[i] -= 2.0 * delta;
      u[i] += 3.0 * delta;
      ++inside;
    } else {
      rho[i] += 1e3;
      p[i] += 1e3;
      u[i] += 1e3;
    }
  }
  BOOST_TEST_REQUIRE(inside % 2 == 1);  // 1001 points: 501 × 0.01 and 500 × 0.02
  const double mean = (501 * 0.01 + 500 * 0.02) / 1001.0;
  const auto e = l1_errors(s, x0, t, x, rho, p, u, -0.5, 0.5);
  BOOST_TEST(e.count == inside);
  BOOST_TEST(std::abs(e.density - mean) <= 1e-12);
  BOOST_TEST(std::abs(e.pressure - 2.0 * mean) <= 1e-12);
  BOOST_TEST(std::abs(e.velocity - 3.0 * mean) <= 1e-12);

  // Shifted discontinuity: sampling with x0 = 0.25 and evaluating at the same x0 is exact.
  for (std::size_t i = 0; i < n; ++i) {
    const auto w = s.sample((x[i] - 0.25) / t);
    rho[i] = w.density;
    p[i] = w.pressure;
    u[i] = w.velocity;
  }
  const auto shifted = l1_errors(s, 0.25, t, x, rho, p, u, -1.0, 1.0);
  BOOST_TEST(shifted.density <= 1e-15);
  // t = 0: the initial data; empty window: count 0, NaN.
  const auto initial = l1_errors(s, 0.25, 0.0, x, rho, p, u, -1.0, -0.9);
  BOOST_TEST(initial.count > 0u);
  BOOST_TEST(initial.density <= 1e-15);
  const auto empty = l1_errors(s, 0.0, t, x, rho, p, u, 2.0, 3.0);
  BOOST_TEST(empty.count == 0u);
  BOOST_TEST(std::isnan(empty.density));
}

BOOST_AUTO_TEST_SUITE_END()
