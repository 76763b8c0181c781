// Integrators: the hand-rolled RK2 (13)–(21) and ARKODE ERKStep on the same Rhs.
// - the SUNDIALS 6.4 FSAL defect and its workaround (fails without the workaround);
// - Rhs evaluations per step;
// - time-stepping order 2 on a smooth sound wave for rk2, ARKODE midpoint and Heun–Euler;
// - energy drift shrinking at second order with the Courant number.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstring>
#include <numbers>

#include <sundials/sundials_config.h>  // SUNDIALS_VERSION_MAJOR/MINOR (the FSAL defect)
#if !defined(SUNDIALS_VERSION_MAJOR) || !defined(SUNDIALS_VERSION_MINOR)
#error "sundials_config.h defines no SUNDIALS_VERSION_MAJOR/MINOR: fsal_defect_workaround cannot tell the version"
#endif

#include "sphark/integrate/integrator.hpp"
#include "sphark/rhs.hpp"
#include "support.hpp"

using namespace sphark;

namespace {

// y' = λ y component-wise, with a constant "CFL" limit so every integrator takes the same
// fixed step dt = K × limit.
class LinearOde final : public OdeSystem {
 public:
  explicit LinearOde(std::vector<double> lambda, double limit) : lambda_(std::move(lambda)) { limits_.signal_dt = limit; }
  int evaluate(double, const double* y, double* ydot) override {
    for (std::size_t i = 0; i < lambda_.size(); ++i) ydot[i] = lambda_[i] * y[i];
    ++evaluations_;
    return 0;
  }
  std::size_t state_size() const override { return lambda_.size(); }
  const std::vector<double>& lambda() const { return lambda_; }

 private:
  std::vector<double> lambda_;
};

IntegratorSettings arkode_fixed(const std::string& table, double courant) {
  IntegratorSettings s;
  s.method = IntegratorMethod::arkode;
  s.mode = StepMode::fixed;
  s.table = table;
  s.courant_number = courant;
  return s;
}

IntegratorSettings rk2(double courant) {
  IntegratorSettings s;
  s.method = IntegratorMethod::rk2;
  s.courant_number = courant;
  return s;
}

std::vector<double> integrate(Integrator& in, double t_end) {
  while (in.time() < t_end) in.step(t_end);
  return {in.state().begin(), in.state().end()};
}

// Heun's method written out: y* = y + dt f(y); y+ = y + dt/2 (f(y) + f(y*)).
std::vector<double> hand_heun(const LinearOde& ode, std::vector<double> y, double dt, int steps) {
  for (int s = 0; s < steps; ++s)
    for (std::size_t i = 0; i < y.size(); ++i) {
      const double l = ode.lambda()[i];
      const double k1 = l * y[i], k2 = l * (y[i] + dt * k1);
      y[i] = y[i] + dt * (0.5 * k1 + 0.5 * k2);
    }
  return y;
}

double max_rel_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]) / std::max(std::abs(b[i]), 1e-300));
  return m;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(integrators)

// SUNDIALS issue #311 (6.4.x): Heun–Euler's last stage time is 1, so ERKStep reuses the last
// stage derivative f(y*) as the next first stage instead of f(y^{n+1}). With the no-op
// post-process workaround ERKStep equals a hand-written Heun to round-off; without it, it
// does not. This test fails if the workaround is removed.
BOOST_AUTO_TEST_CASE(fsal_defect_workaround) {
  const double dt = 0.01;
  const int steps = 50;
  LinearOde ode({-1.0, -3.0, 0.5}, dt);  // K = 1 → dt = 0.01
  const std::vector<double> y0 = {1.0, 2.0, -1.0};
  const auto exact_heun = hand_heun(ode, y0, dt, steps);
  const double t_end = dt * steps;

  auto fixed = make_arkode(arkode_fixed("ARKODE_HEUN_EULER_2_1_2", 1.0), ode, y0, 0.0, ArkodeOptions{true});
  const auto with = integrate(*fixed, t_end);
  BOOST_TEST(fixed->counters().steps == steps);
  // Round-off of 50 steps of a 2-stage method: 1e-13 relative is generous and still 9 orders
  // below the defect's effect.
  BOOST_TEST(max_rel_diff(with, exact_heun) < 1e-13);
  // 2 evaluations per step plus one: with the workaround ERKStep evaluates f(y^{n+1}) at the
  // end of every step (the next first stage, whose limits give the next CFL step), so the
  // evaluations are f(y0), then (stage 2, end of step) per step. No extra CFL evaluation.
  BOOST_TEST(fixed->counters().rhs_evaluations == 2 * steps + 1);

  auto broken = make_arkode(arkode_fixed("ARKODE_HEUN_EULER_2_1_2", 1.0), ode, y0, 0.0, ArkodeOptions{false});
  const auto without = integrate(*broken, t_end);
  // Whether ERKStep without the workaround is wrong depends on the SUNDIALS found (CMake takes
  // any >= 6.4): the defect is fixed in 6.7.0 (its changelog: "methods with c_s = 1 but
  // a_{s,j} != b_j were incorrectly treated as having the first same as last property").
#if SUNDIALS_VERSION_MAJOR < 6 || (SUNDIALS_VERSION_MAJOR == 6 && SUNDIALS_VERSION_MINOR < 7)
  // The defect: the stale stage makes the result differ from Heun by far more than round-off
  // (measured: ~1e-4 relative here, i.e. first-order error).
  BOOST_TEST(max_rel_diff(without, exact_heun) > 1e-6);
#else
  // A fixed ERKStep is Heun without help: the same round-off bound as with the workaround.
  BOOST_TEST(max_rel_diff(without, exact_heun) < 1e-13);
#endif
}

// Every table whose last stage time is 1 is affected; a truly FSAL table (Dormand–Prince) and
// c_s < 1 tables are not. With the workaround each fixed-step method equals its own order:
// halving dt divides the error against the exact solution by 2^p.
BOOST_AUTO_TEST_CASE(fixed_step_tables_reach_their_order) {
  struct Case {
    const char* table;
    int order;
  };
  for (const Case& c : {Case{"midpoint", 2}, Case{"ARKODE_HEUN_EULER_2_1_2", 2}, Case{"ARKODE_BOGACKI_SHAMPINE_4_2_3", 3},
                        Case{"ARKODE_ARK324L2SA_ERK_4_2_3", 3}, Case{"ARKODE_ZONNEVELD_5_3_4", 4},
                        Case{"ARKODE_SAYFY_ABURUB_6_3_4", 4}}) {
    double err[2];
    for (int k = 0; k < 2; ++k) {
      const double dt = 0.05 / (1 << k);
      LinearOde ode({-1.0, -2.0}, dt);
      auto in = make_arkode(arkode_fixed(c.table, 1.0), ode, std::vector<double>{1.0, 1.0}, 0.0, ArkodeOptions{});
      const auto y = integrate(*in, 1.0);
      err[k] = std::max(std::abs(y[0] - std::exp(-1.0)), std::abs(y[1] - std::exp(-2.0)));
    }
    const double order = std::log2(err[0] / err[1]);
    // Asymptotic order ± 0.3: at these steps the next term of the error is still visible.
    BOOST_TEST(std::abs(order - c.order) < 0.3, c.table << ": measured order " << order);
  }
}

BOOST_AUTO_TEST_CASE(rk2_equals_hand_written_midpoint_with_two_evaluations_per_step) {
  const double dt = 0.02;
  LinearOde ode({-1.0, 2.0}, dt);
  auto in = make_integrator(rk2(1.0), ode, std::vector<double>{1.0, 1.0});
  const auto y = integrate(*in, 1.0);
  std::vector<double> ref = {1.0, 1.0};
  for (int s = 0; s < 50; ++s)
    for (std::size_t i = 0; i < 2; ++i) {
      const double l = ode.lambda()[i];
      ref[i] = ref[i] + dt * l * (ref[i] + 0.5 * dt * l * ref[i]);
    }
  BOOST_TEST(max_rel_diff(y, ref) < 1e-13);
  BOOST_TEST(in->counters().steps == 50);
  BOOST_TEST(in->counters().rhs_evaluations == 100);
}

BOOST_AUTO_TEST_CASE(last_step_lands_on_the_output_time) {
  LinearOde ode({-1.0}, 0.3);
  auto in = make_integrator(rk2(1.0), ode, std::vector<double>{1.0});
  in->step(0.5);
  BOOST_TEST(in->time() == 0.3);
  in->step(0.5);
  BOOST_TEST(in->time() == 0.5);  // cut from 0.3 to 0.2
}

// Order 2 on the SPH equations themselves: a small-amplitude sound wave (smooth), error
// against a reference of the same N with a 16× smaller Courant number.
BOOST_AUTO_TEST_CASE(sph_time_stepping_order_two) {
  const auto wave = testing::sound_wave(100, 1e-3);
  const double t_end = 0.3;
  auto run = [&](const IntegratorSettings& s) {
    auto sys = make_system(wave.params, wave.constants);
    auto in = make_integrator(s, *sys, wave.y0);
    return integrate(*in, t_end);
  };
  const auto reference = run(rk2(0.4 / 32));
  auto error = [&](const std::vector<double>& y) {
    double e = 0.0;
    for (std::size_t i = 0; i < y.size(); ++i) e = std::max(e, std::abs(y[i] - reference[i]));
    return e;
  };
  for (const auto& make : {+[](double K) { return rk2(K); }, +[](double K) { return arkode_fixed("midpoint", K); },
                           +[](double K) { return arkode_fixed("ARKODE_HEUN_EULER_2_1_2", K); }}) {
    const double e1 = error(run(make(0.4))), e2 = error(run(make(0.2))), e3 = error(run(make(0.1)));
    const double p1 = std::log2(e1 / e2), p2 = std::log2(e2 / e3);
    BOOST_TEST_MESSAGE("order " << make(0.1).table << ": errors " << e1 << " " << e2 << " " << e3 << " -> " << p1 << " "
                                << p2);
    // The acceptance band for a second-order method.
    BOOST_TEST((p1 >= 1.8 && p1 <= 2.2), "measured order " << p1);
    BOOST_TEST((p2 >= 1.8 && p2 <= 2.2), "measured order " << p2);
  }
}

// Energy: the Rhs conserves Σ m(½u² + E) exactly in continuous time (antisymmetric pairs), so
// the drift of a run is the time-stepping error alone and must vanish at least at the
// method's order 2 as K → 0. On an oscillation it vanishes faster: a 2-stage RK2 has
// |R(iθ)|² = 1 + θ⁴/4, an energy error O(Δt⁴) per step and O(Δt³) over a run (measured
// ratios 10.7 and 27 per halving of K, printed by the test). A first-order scheme (ratio
// 2) or an Rhs that does not conserve energy (no decrease) fails.
BOOST_AUTO_TEST_CASE(energy_drift_vanishes_at_least_at_second_order_in_courant_number) {
  const auto wave = testing::sound_wave(100, 0.05, true);
  auto drift = [&](double K) {
    auto sys = make_system(wave.params, wave.constants);
    auto in = make_integrator(rk2(K), *sys, wave.y0);
    auto energy = [&](std::span<const double> y) {
      const ConstStateView v(y.data(), sys->layout());
      double e = 0.0;
      for (std::size_t i = 0; i < v.count(); ++i)
        e += wave.constants.mass[i] * (0.5 * v.u(i, 0) * v.u(i, 0) + v.e(i));
      return e;
    };
    const double e0 = energy(in->state());
    integrate(*in, 0.5);
    return std::abs(energy(in->state()) - e0) / e0;
  };
  const double d1 = drift(0.4), d2 = drift(0.2), d3 = drift(0.1);
  BOOST_TEST_MESSAGE("energy drift at K = 0.4, 0.2, 0.1: " << d1 << " " << d2 << " " << d3 << "; orders "
                                                            << std::log2(d1 / d2) << " " << std::log2(d2 / d3));
  BOOST_TEST(std::log2(d1 / d2) >= 1.8, "ratio " << d1 / d2);
  BOOST_TEST(std::log2(d2 / d3) >= 1.8, "ratio " << d2 / d3);
}

// ---- CVODE Adams and changes of the particle set (issue 5) ----------------------------

namespace {

// y' = λ_i y_i whose number of components changes between steps (a stand-in for inflow and
// outflow), with a constant CFL limit.
class ResizableOde final : public OdeSystem {
 public:
  ResizableOde(std::vector<double> l, double limit) : lambda(std::move(l)) { limits_.signal_dt = limit; }
  int evaluate(double, const double* y, double* ydot) override {
    for (std::size_t i = 0; i < lambda.size(); ++i) ydot[i] = lambda[i] * y[i];
    ++evaluations_;
    return 0;
  }
  std::size_t state_size() const override { return lambda.size(); }
  std::vector<double> lambda;
};

IntegratorSettings adaptive(IntegratorMethod m, const std::string& table, double rtol) {
  IntegratorSettings s;
  s.method = m;
  s.mode = StepMode::adaptive;
  s.table = table;
  s.rtol = rtol;
  s.atol = rtol * 1e-3;
  s.courant_number = 0.3;
  return s;
}

// Runs 0 → 0.4 on 2 components, grows to 4 (the 2 kept, 2 new), runs to 0.8, shrinks to 1
// (component 3 kept: a middle one leaves, the last moves), runs to 1.2. Returns the final
// state; `fresh` receives, for each piece after a change, the result of a new integrator
// started from the same (t, y) (for the comparisons of one-step fixed methods).
struct ResizeRun {
  std::vector<double> final_state, fresh_after_grow, after_grow, fresh_final;
  IntegratorCounters counters;
  long steps_before_change = 0;
};
ResizeRun resize_run(const IntegratorSettings& s) {
  ResizeRun r;
  ResizableOde ode({-1.0, -2.0}, 0.02);
  auto in = make_integrator(s, ode, std::vector<double>{1.0, 1.0});
  integrate(*in, 0.4);
  r.steps_before_change = in->counters().steps;
  std::vector<double> y{in->state()[0], in->state()[1], 1.0, 2.0};
  ode.lambda = {-1.0, -2.0, -0.5, 1.0};
  in->reinitialize(y, 0.4);
  {
    ResizableOde copy({-1.0, -2.0, -0.5, 1.0}, 0.02);
    auto f = make_integrator(s, copy, y, 0.4);
    r.fresh_after_grow = integrate(*f, 0.8);
  }
  r.after_grow = integrate(*in, 0.8);
  const std::vector<double> y1{r.after_grow[3]};
  ode.lambda = {1.0};
  in->reinitialize(y1, 0.8);
  {
    ResizableOde copy({1.0}, 0.02);
    auto f = make_integrator(s, copy, y1, 0.8);
    r.fresh_final = integrate(*f, 1.2);
  }
  r.final_state = integrate(*in, 1.2);
  r.counters = in->counters();
  return r;
}

// Exact: y0 = (1, 1) with λ = (−1, −2) to 0.4; new components (1, 2) with λ = (−0.5, 1) from
// 0.4 to 0.8; then component 3 alone (λ = 1) to 1.2: 2 e^{0.4} e^{0.4}.
std::vector<double> exact_after_grow() {
  return {std::exp(-0.8), std::exp(-1.6), std::exp(-0.2), 2.0 * std::exp(0.4)};
}
double exact_final() { return 2.0 * std::exp(0.8); }

}  // namespace

// One-step fixed-step methods keep no history: after a change of size the run must be the
// same, to round-off, as a new integrator started from the same (t, y). A stage or derivative
// left over from the old set (ERKStep's FSAL reuse, a stale cache) would break this; a wrong
// size would crash or throw.
BOOST_AUTO_TEST_CASE(reinitialize_fixed_step_equals_a_fresh_start) {
  for (const auto& s : {rk2(0.5), arkode_fixed("midpoint", 0.5), arkode_fixed("ARKODE_HEUN_EULER_2_1_2", 0.5),
                        arkode_fixed("ARKODE_DORMAND_PRINCE_7_4_5", 0.5)}) {
    const auto r = resize_run(s);
    BOOST_TEST_REQUIRE(r.after_grow.size() == 4u);
    BOOST_TEST_REQUIRE(r.final_state.size() == 1u);
    BOOST_TEST(max_rel_diff(r.after_grow, r.fresh_after_grow) < 1e-14, s.table);
    BOOST_TEST(max_rel_diff(r.final_state, r.fresh_final) < 1e-14, s.table);
    // And the values are right: dt = 0.01, second order, λ ≤ 2 over ≤ 0.8 → relative error
    // ≤ ~(λ dt)² λ t / 6 ≈ 1e-4; 1e-3 leaves room and still catches a lost piece.
    BOOST_TEST(max_rel_diff(r.after_grow, exact_after_grow()) < 1e-3, s.table);
    BOOST_TEST(std::abs(r.final_state[0] / exact_final() - 1.0) < 1e-3, s.table);
    // 0.4 / 0.01 steps per piece (±1 for the last step's round-off): the counters keep counting.
    BOOST_TEST(r.steps_before_change >= 40);
    BOOST_TEST(r.counters.steps >= 3 * 40 - 2, s.table << ": " << r.counters.steps);
    BOOST_TEST(r.counters.steps <= 3 * 41, s.table << ": " << r.counters.steps);
  }
}

// Multistep / adaptive integrators restart their history from the new state: the error against
// the exact solution stays at the tolerance's level after growing and shrinking, and the step
// counters keep counting across the change.
BOOST_AUTO_TEST_CASE(reinitialize_adaptive_and_cvode_continue_with_the_right_values) {
  const double rtol = 1e-7;
  for (const auto& s :
       {adaptive(IntegratorMethod::arkode, "ARKODE_HEUN_EULER_2_1_2", rtol),
        adaptive(IntegratorMethod::arkode, "ARKODE_BOGACKI_SHAMPINE_4_2_3", rtol),
        adaptive(IntegratorMethod::arkode, "ARKODE_DORMAND_PRINCE_7_4_5", rtol), adaptive(IntegratorMethod::cvode, "", rtol)}) {
    const auto r = resize_run(s);
    BOOST_TEST_REQUIRE(r.final_state.size() == 1u);
    // Local error control at rtol over ~10–100 steps per piece: global error a few hundred
    // rtol at most (measured ≤ 1e-5 for all four).
    BOOST_TEST(max_rel_diff(r.after_grow, exact_after_grow()) < 300 * rtol, s.table);
    BOOST_TEST(std::abs(r.final_state[0] / exact_final() - 1.0) < 300 * rtol, s.table);
    BOOST_TEST(r.counters.steps > r.steps_before_change, s.table);
    // The CFL cap K·limit = 0.3 × 0.02 = 0.006 holds in every piece: ≥ 0.4 / 0.006 ≈ 67 steps each.
    BOOST_TEST(r.counters.steps >= 3 * 66, s.table << ": " << r.counters.steps);
  }
}

// A change of the particle set between two output times (inflow, outflow, a decomposed run's
// migration) re-initialises the integrator on the way to the same output time: the steps after
// it must still land on that time, not run past it. ERKStepReset clears ARKODE's stop time (a
// defect of sphark's adaptive ARKODE until it set the stop time again after every reset: its
// snapshots came out at t = 0.1015 and 0.3011 for output times 0.1 and 0.3 in channel_subsonic_2d).
BOOST_AUTO_TEST_CASE(reinitialize_between_output_times_still_lands_on_the_output_time) {
  for (const auto& s : {rk2(0.5), arkode_fixed("midpoint", 0.5), adaptive(IntegratorMethod::arkode, "", 1e-6),
                        adaptive(IntegratorMethod::cvode, "", 1e-6)}) {
    ResizableOde ode({-1.0, -2.0}, 0.02);
    auto in = make_integrator(s, ode, std::vector<double>{1.0, 1.0});
    for (int k = 0; k < 5; ++k) in->step(0.5);  // part of the way (dt <= 0.006 · 2 per step)
    BOOST_TEST_REQUIRE(in->time() < 0.5);
    const std::vector<double> y(in->state().begin(), in->state().end());
    in->reinitialize(y, in->time());
    while (in->time() < 0.5) in->step(0.5);
    BOOST_TEST(in->time() == 0.5, s.table << " method " << int(s.method));
  }
}

namespace {
// y' = −y that fails for good (unrecoverable, < 0) from its `fail_at`-th evaluation on.
class FailingOde final : public OdeSystem {
 public:
  explicit FailingOde(long fail_at) : fail_at_(fail_at) { limits_.signal_dt = 0.02; }
  int evaluate(double, const double* y, double* ydot) override {
    if (++calls_ >= fail_at_) return -1;
    for (std::size_t i = 0; i < 3; ++i) ydot[i] = -double(i + 1) * y[i];
    ++evaluations_;
    return 0;
  }
  std::size_t state_size() const override { return 3; }

 private:
  long fail_at_, calls_ = 0;
};
}  // namespace

// A step that fails leaves the integrator at the last accepted state and time, bitwise: what
// state() then shows (and a run writes as its last snapshot) is a state of the run, never a
// stage. The failure comes in the middle of a step (an odd evaluation count for the two-stage
// methods, several for the others).
BOOST_AUTO_TEST_CASE(a_failed_step_leaves_the_last_accepted_state) {
  for (const auto& s : {rk2(0.5), arkode_fixed("midpoint", 0.5), arkode_fixed("ARKODE_HEUN_EULER_2_1_2", 0.5),
                        adaptive(IntegratorMethod::arkode, "ARKODE_DORMAND_PRINCE_7_4_5", 1e-6),
                        adaptive(IntegratorMethod::cvode, "", 1e-6)})
    for (long fail_at : {11L, 24L, 37L}) {
      FailingOde ode(fail_at);
      auto in = make_integrator(s, ode, std::vector<double>{1.0, 1.0, 1.0});
      std::vector<double> accepted(in->state().begin(), in->state().end());
      double t_accepted = in->time();
      bool threw = false;
      for (int k = 0; k < 1000 && !threw; ++k) {
        try {
          in->step(10.0);
          accepted.assign(in->state().begin(), in->state().end());
          t_accepted = in->time();
        } catch (const IntegrationError&) {
          threw = true;
        }
      }
      BOOST_TEST_REQUIRE(threw, s.table << " fail_at " << fail_at);
      BOOST_TEST(t_accepted > 0.0, s.table << " fail_at " << fail_at);  // some steps were taken
      BOOST_TEST(in->time() == t_accepted, s.table << " fail_at " << fail_at);
      BOOST_TEST(std::memcmp(in->state().data(), accepted.data(), sizeof(double) * accepted.size()) == 0,
                 s.table << " fail_at " << fail_at << ": the state after the failure is not the last accepted one");
    }
}

BOOST_AUTO_TEST_CASE(reinitialize_rejects_a_state_of_the_wrong_size) {
  ResizableOde ode({-1.0, -2.0}, 0.02);
  for (const auto& s : {rk2(0.5), arkode_fixed("midpoint", 0.5), adaptive(IntegratorMethod::cvode, "", 1e-6)}) {
    auto in = make_integrator(s, ode, std::vector<double>{1.0, 1.0});
    BOOST_CHECK_THROW(in->reinitialize(std::vector<double>{1.0, 2.0, 3.0}, 0.0), std::invalid_argument);
  }
}

// CVODE Adams: the global error falls with rtol (non-stiff problem, no CFL cap in the way),
// and with a tight CFL limit every step respects the cap (CVodeSetMaxStep before each step).
BOOST_AUTO_TEST_CASE(cvode_adams_error_follows_rtol_and_the_cfl_cap) {
  double previous = 1.0;
  for (double rtol : {1e-4, 1e-6, 1e-8}) {
    LinearOde ode({-1.0, -2.0}, 10.0);  // cap K·10 = 3: accuracy-limited
    auto in = make_integrator(adaptive(IntegratorMethod::cvode, "", rtol), ode, std::vector<double>{1.0, 1.0});
    const auto y = integrate(*in, 1.0);
    const double err = std::max(std::abs(y[0] / std::exp(-1.0) - 1.0), std::abs(y[1] / std::exp(-2.0) - 1.0));
    BOOST_TEST_MESSAGE("cvode rtol " << rtol << ": error " << err << ", " << in->counters().steps << " steps");
    BOOST_TEST(err < 100 * rtol);
    BOOST_TEST(err < previous);  // 100× tighter rtol: the error falls (measured ≥ 30× each time)
    BOOST_TEST(in->counters().accuracy_limited > in->counters().stability_limited);
    previous = err;
  }
  LinearOde ode({-1.0, -2.0}, 0.01);  // cap 0.003: 1/0.003 = 334 steps at least
  auto in = make_integrator(adaptive(IntegratorMethod::cvode, "", 1e-3), ode, std::vector<double>{1.0, 1.0});
  integrate(*in, 1.0);
  BOOST_TEST(in->counters().steps >= 334);
  BOOST_TEST(in->counters().stability_limited > in->counters().accuracy_limited);
}

// The settings in a description read as given (%g): std::to_string's 6 decimals printed
// K = 1e-300 and rtol = 1e-10 as 0.000000.
BOOST_AUTO_TEST_CASE(descriptions_print_the_settings) {
  LinearOde ode({-1.0}, 0.1);
  BOOST_TEST(make_integrator(rk2(0.3), ode, std::vector<double>{1.0})->description() == "rk2 (explicit midpoint (13)-(21), K = 0.3)");
  BOOST_TEST(make_integrator(rk2(1e-300), ode, std::vector<double>{1.0})->description() ==
             "rk2 (explicit midpoint (13)-(21), K = 1e-300)");
  for (const IntegratorMethod m : {IntegratorMethod::arkode, IntegratorMethod::cvode}) {
    const std::string d = make_integrator(adaptive(m, "ARKODE_HEUN_EULER_2_1_2", 1e-10), ode, std::vector<double>{1.0})->description();
    BOOST_TEST(d.find("rtol=1e-10 atol=1e-13") != std::string::npos, d);
    BOOST_TEST(d.find("K=0.3") != std::string::npos, d);
  }
}

BOOST_AUTO_TEST_SUITE_END()
