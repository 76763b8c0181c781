// The paper's shock tube (SPEC §3) end to end: cases/shock_tube_1d.toml through set-up, the
// integrators, the output file and the exact Riemann solution.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "sphark/analysis/shock_tube.hpp"
#include "sphark/config.hpp"
#include "sphark/integrate/integrator.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/run.hpp"
#include "sphark/setup.hpp"
#include "sphark/simulation.hpp"
#include "support.hpp"

using namespace sphark;

namespace {

const std::string case_1d = testing::source_path("cases/shock_tube_1d.toml");

struct Result {
  std::vector<double> y;
  IntegratorCounters counters;
  std::vector<double> mass;
};

Result integrate_case(const Scene& scene) {
  const auto ic = make_initial_conditions(scene);
  Simulation sim(scene, 1);
  sim.advance_to(scene.end_time());
  return {{sim.state().begin(), sim.state().end()}, sim.integrator().counters(), ic.constants.mass};
}

std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("sphark_test_" + std::to_string(::getpid()) + "_" + name);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(shock_tube)

// DESIGN principle 1: ARKODE with the explicit midpoint table and the same CFL step sequence
// is the hand-rolled RK2. Both compute y + (Δt/2) f and y + Δt f with the same operations, so
// the only difference allowed is round-off accumulated over ~1100 steps: 1e-12 relative
// (measured with SUNDIALS 6.4.1: bitwise equal, 0).
BOOST_AUTO_TEST_CASE(arkode_midpoint_reproduces_rk2) {
  const Scene a = load_scene(case_1d, {"integrator.method=\"rk2\""});
  const Scene b = load_scene(case_1d, {"integrator.method=\"arkode\"", "integrator.table=\"midpoint\""});
  const auto ra = integrate_case(a), rb = integrate_case(b);
  BOOST_TEST_REQUIRE(ra.y.size() == rb.y.size());
  BOOST_TEST(ra.counters.steps == rb.counters.steps);
  const StateLayout l{1, ra.y.size() / 4, 0};
  const ConstStateView va(ra.y.data(), l), vb(rb.y.data(), l);
  const std::pair<std::span<const double>, std::span<const double>> blocks[] = {
      {va.positions(), vb.positions()}, {va.velocities(), vb.velocities()}, {va.densities(), vb.densities()},
      {va.energies(), vb.energies()}};
  const char* names[] = {"position", "velocity", "density", "energy"};
  for (int k = 0; k < 4; ++k) {
    double scale = 0.0, diff = 0.0;
    for (std::size_t i = 0; i < l.n; ++i) {
      scale = std::max(scale, std::abs(blocks[k].first[i]));
      diff = std::max(diff, std::abs(blocks[k].first[i] - blocks[k].second[i]));
    }
    BOOST_TEST_MESSAGE(names[k] << ": rk2 and ARKODE midpoint differ by " << diff << " of " << scale);
    BOOST_TEST(diff <= 1e-12 * scale, names[k] << ": max difference " << diff << " of " << scale);
  }
  // Work: rk2 makes exactly 2 evaluations per step; ERKStep midpoint the same plus at most
  // one at set-up (the CFL evaluation of y^n is its first stage).
  BOOST_TEST(ra.counters.rhs_evaluations == 2 * ra.counters.steps);
  BOOST_TEST(rb.counters.rhs_evaluations <= 2 * rb.counters.steps + 1);
}

// Pair forces are antisymmetric, so any Runge–Kutta method conserves Σ m u exactly up to
// round-off: the sum starts at 0 and its change stays at the round-off of Σ m|u|.
BOOST_AUTO_TEST_CASE(momentum_conserved_over_a_run) {
  const Scene s = load_scene(case_1d);
  const auto r = integrate_case(s);
  const ConstStateView y(r.y.data(), StateLayout{1, r.mass.size(), 0});
  double p = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < y.count(); ++i) {
    p += r.mass[i] * y.u(i, 0);
    scale += r.mass[i] * std::abs(y.u(i, 0));
  }
  // ~2000 evaluations, each adding round-off ~1e-16 of the terms: 1e-13 is a safe ceiling.
  BOOST_TEST(std::abs(p) <= 1e-13 * scale, "Σ m u = " << p << " of Σ m|u| = " << scale);
}

// Accuracy against the exact solution at t = 0.3 (|x| < 0.5, docs/validation.md): at N = 1000
// the L1 errors are those measured (ρ 0.016494, p 0.010689, u 0.008186, the same as a mature
// standard-SPH code with this scheme; equal in the AVX2 and portable builds) within 2% — room for
// another compiler's round-off, while a change to the scheme moves them by more (the Morris-type
// mutations of the mutation check move L1(ρ) by ≥ 5%) —, and the error falls from N = 200 to
// N = 1000 (measured ratio 0.33: SPH converges).
BOOST_AUTO_TEST_CASE(l1_error_against_exact_solution) {
  double err_rho[2];
  const std::size_t counts[2] = {200, 1000};
  for (int k = 0; k < 2; ++k) {
    const auto file = temp_file("st" + std::to_string(counts[k]) + ".h5");
    const Scene s = load_scene(case_1d, {"particles.count=" + std::to_string(counts[k]), "output.times=[0.3]"});
    RunOptions opt;
    opt.output = file.string();
    opt.overwrite = true;
    const auto summary = run(s, opt);
    BOOST_TEST_REQUIRE(!summary.failed);
    const auto out = io::read_output(file.string());
    std::filesystem::remove(file);
    std::filesystem::remove(io::xdmf_path_for(file.string()));
    const auto tube = analysis::shock_tube_of(s);
    const auto& snap = out.snapshots.back();
    BOOST_TEST(snap.time == 0.3);
    const auto e = analysis::l1_errors(tube.solution, tube.x0, snap.time, snap.position, snap.density, snap.pressure,
                                       snap.velocity, -0.5, 0.5);
    BOOST_TEST_MESSAGE("N = " << counts[k] << ": L1 rho " << e.density << " p " << e.pressure << " u " << e.velocity);
    err_rho[k] = e.density;
    if (counts[k] == 1000) {
      BOOST_TEST(std::abs(e.density / 0.016494 - 1.0) < 0.02);
      BOOST_TEST(std::abs(e.pressure / 0.010689 - 1.0) < 0.02);
      BOOST_TEST(std::abs(e.velocity / 0.008186 - 1.0) < 0.02);
    }
  }
  BOOST_TEST(err_rho[1] < 0.75 * err_rho[0]);  // measured ratio 0.33
}

BOOST_AUTO_TEST_CASE(exact_solution_of_the_case_is_the_papers) {
  const auto tube = analysis::shock_tube_of(load_scene(case_1d));
  BOOST_TEST(std::abs(tube.solution.p_star - 0.51123) < 5e-6);
  BOOST_TEST(std::abs(tube.solution.u_star - 0.48634) < 5e-6);
  BOOST_TEST(tube.x0 == 0.0);
}

BOOST_AUTO_TEST_CASE(sod_and_2d_cases_set_up) {
  const Scene sod = load_scene(testing::source_path("cases/sod_1d.toml"));
  const auto ic = make_initial_conditions(sod);
  BOOST_TEST(ic.constants.mass.size() == 1000u);
  // Equal masses up to the rounding of the counts to integers (888.9 → 889 and 111.1 → 111
  // particles, relative 1/111); spacings in the inverse density ratio 1 : 8, h from the wider.
  const double rounding = 1.0 / 111.0;
  BOOST_TEST(std::abs(ic.constants.mass.front() / ic.constants.mass.back() - 1.0) < rounding);
  const double dx_left = ic.state[1] - ic.state[0], dx_right = ic.state[999] - ic.state[998];
  BOOST_TEST(std::abs(dx_right / dx_left / 8.0 - 1.0) < rounding);
  BOOST_TEST(std::abs(ic.parameters.h - 1.3 * dx_right) < 1e-12);
  const auto tube = analysis::shock_tube_of(sod);
  BOOST_TEST(std::abs(tube.solution.p_star - 0.30313) < 5e-6);

  const Scene st2 = load_scene(testing::source_path("cases/shock_tube_2d.toml"));
  const auto ic2 = make_initial_conditions(st2);
  BOOST_TEST(ic2.constants.mass.size() == 30000u);
  BOOST_TEST(std::abs(ic2.spacing - 0.002) < 1e-12);
}

BOOST_AUTO_TEST_SUITE_END()
