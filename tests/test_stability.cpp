// Stability cases of issue 5: the set-up keys they need ([[regions]] velocity_radial, [blast],
// [perturbation]), CVODE through the case reader, and how a run that blows up ends (a
// documented IntegrationError, never silent NaN). The measurements themselves (Courant sweep,
// strong shocks, Sedov, Noh, long run) are `sphark bench stability`: too long for unit tests.
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <unistd.h>

#include "sphark/analysis/shock_tube.hpp"
#include "bench/accuracy.hpp"
#include "sphark/config.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/run.hpp"
#include "sphark/setup.hpp"
#include "support.hpp"

using namespace sphark;

namespace {

std::string case_error(const std::string& path, const std::vector<std::string>& overrides) {
  try {
    const Scene s = load_scene(path, overrides);
    make_initial_conditions(s);
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

BOOST_AUTO_TEST_SUITE(stability)

// Sedov: the blast energy is all deposited, with a specific energy following the cubic-spline
// profile of support blast.radius = 0.1 (so only particles within it, decreasing with r).
BOOST_AUTO_TEST_CASE(blast_deposits_its_energy_in_the_central_particles) {
  const Scene s = load_scene(testing::source_path("cases/sedov_2d.toml"));
  BOOST_TEST_REQUIRE(s.blast.has_value());
  const auto ic = make_initial_conditions(s);
  const ConstStateView y(ic.state.data(), StateLayout{2, ic.constants.mass.size(), 0});
  const double e_ambient = 1e-4 / (0.4 * 1.0);
  double deposited = 0.0;
  std::vector<std::pair<double, double>> hot;  // (r, ΔE)
  for (std::size_t i = 0; i < y.count(); ++i) {
    const double extra = y.e(i) - e_ambient;
    if (extra > 1e-12) hot.emplace_back(std::hypot(y.x(i, 0), y.x(i, 1)), extra);
    deposited += ic.constants.mass[i] * extra;
  }
  BOOST_TEST(std::abs(deposited - 1.0) < 1e-12);
  BOOST_TEST(hot.size() > 250u);  // ~π 0.1² / 0.01² ≈ 314 lattice points inside the support
  std::sort(hot.begin(), hot.end());
  BOOST_TEST(hot.back().first < 0.1);
  for (std::size_t k = 1; k < hot.size(); ++k) BOOST_TEST(hot[k].second <= hot[k - 1].second * (1 + 1e-12));
  // Validated like the other keys.
  BOOST_TEST(case_error(testing::source_path("cases/sedov_2d.toml"), {"blast.radius=-1.0"}).find("blast.radius") !=
             std::string::npos);
  BOOST_TEST(case_error(testing::source_path("cases/sedov_2d.toml"), {"blast.radius=0.001"}).find("no particle") !=
             std::string::npos);
  BOOST_TEST(case_error(testing::source_path("cases/sedov_2d.toml"), {"blast.centre=[2.0, 0.0]"})
                 .find("inside the domain") != std::string::npos);
  BOOST_TEST(case_error(testing::source_path("cases/sedov_2d.toml"), {"blast.enrgy=1.0"}).find("unknown key") !=
             std::string::npos);
}

// Noh: u = −r̂ about the domain centre, |u| = 1 everywhere.
BOOST_AUTO_TEST_CASE(radial_velocity_points_to_the_centre) {
  const Scene s = load_scene(testing::source_path("cases/noh_2d.toml"), {"particles.count=400"});
  const auto ic = make_initial_conditions(s);
  const ConstStateView s0(ic.state.data(), StateLayout{2, ic.constants.mass.size(), 0});
  BOOST_TEST(s0.count() == 400u);
  for (std::size_t i = 0; i < s0.count(); ++i) {
    const double x = s0.x(i, 0), y = s0.x(i, 1);
    const double u = s0.u(i, 0), v = s0.u(i, 1);
    const double r = std::hypot(x, y);
    BOOST_TEST(std::abs(u + x / r) < 1e-12);
    BOOST_TEST(std::abs(v + y / r) < 1e-12);
  }
  BOOST_TEST(case_error(testing::source_path("cases/noh_2d.toml"), {"regions.0.velocity_radial=\"in\""})
                 .find("velocity_radial") != std::string::npos);
}

// Sound wave: u = A sin(2π k x / L) on the periodic lattice.
BOOST_AUTO_TEST_CASE(perturbation_is_a_sine_along_x) {
  const Scene s = load_scene(testing::source_path("cases/sound_wave_1d.toml"), {"perturbation.wavelengths=2"});
  const auto ic = make_initial_conditions(s);
  const ConstStateView y(ic.state.data(), StateLayout{1, ic.constants.mass.size(), 0});
  for (std::size_t i = 0; i < y.count(); ++i) {
    const double x = y.x(i, 0);
    BOOST_TEST(std::abs(y.u(i, 0) - 0.01 * std::sin(4.0 * std::acos(-1.0) * x)) < 1e-14);
  }
  BOOST_TEST(case_error(testing::source_path("cases/sound_wave_1d.toml"), {"perturbation.wavelengths=0"})
                 .find("perturbation.wavelengths") != std::string::npos);
}

// CVODE by name in the case file runs the paper's shock tube to the accuracy of rk2 (same SPH
// error; CVODE's time-stepping error at rtol 1e-4 is far below it): L1(ρ) within 10% of rk2's.
// An unknown method name lists the valid ones.
BOOST_AUTO_TEST_CASE(cvode_runs_the_shock_tube_by_name) {
  const std::string path = testing::source_path("cases/shock_tube_1d.toml");
  const Scene rk = load_scene(path, {"particles.count=200", "output.times=[0.3]"});
  const Scene cv = load_scene(path, {"particles.count=200", "output.times=[0.3]", "integrator.method=cvode",
                                     "integrator.rtol=1e-4"});
  BOOST_TEST((cv.integrator.method == IntegratorMethod::cvode));
  const auto a = bench::run_case(rk), b = bench::run_case(cv);
  BOOST_TEST_REQUIRE(!a.failed);
  BOOST_TEST_REQUIRE(!b.failed, b.error);
  auto l1 = [](const Scene& s, const bench::CaseRun& r) {
    return analysis::l1_errors_of_state(analysis::shock_tube_of(s), r.layout, r.state, r.time, -0.5, 0.5).density;
  };
  const double ea = l1(rk, a), eb = l1(cv, b);
  BOOST_TEST_MESSAGE("L1(rho) N=200: rk2 " << ea << ", cvode " << eb << " (" << b.counters.steps << " steps, "
                                           << b.counters.stability_limited << " CFL-limited)");
  BOOST_TEST(std::abs(eb / ea - 1.0) < 0.1);
  const std::string msg = case_error(path, {"integrator.method=cvod"});
  BOOST_TEST(msg.find("valid: \"rk2\", \"arkode\", \"cvode\"") != std::string::npos, msg);
}

// The blow-up the Courant sweep finds (`sphark bench stability --parts courant`): the paper's
// shock tube with the two-stage methods at K = 1.9 (stable up to K = 1.4 at N = 1000, measured)
// goes non-physical at the shock within a few dozen steps. It must stop as documented — failed
// summary, an error naming time, step, particle and reason, every snapshot kept and the last
// one a real (finite) state — and never run on into NaN.
BOOST_AUTO_TEST_CASE(courant_blow_up_stops_with_the_documented_error) {
  for (const char* method : {"rk2", "arkode"}) {
    const auto out = std::filesystem::temp_directory_path() /
                     ("sphark_test_" + std::to_string(::getpid()) + "_blowup_" + method + ".h5");
    const Scene s = load_scene(testing::source_path("cases/shock_tube_1d.toml"),
                               {"particles.count=200", "integrator.courant=1.9", std::string("integrator.method=") + method,
                                "output.times=[0.01, 0.3]", "output.file=\"" + out.string() + "\""});
    RunOptions opt;
    opt.overwrite = true;
    const RunSummary r = run(s, opt);
    BOOST_TEST(r.failed, method);
    BOOST_TEST(r.end_time < 0.3);
    BOOST_TEST(r.error.find("integration stopped at t = ") != std::string::npos, r.error);
    BOOST_TEST(r.error.find(", step ") != std::string::npos, r.error);
    BOOST_TEST(r.error.find("particle id ") != std::string::npos, r.error);
    BOOST_TEST((r.error.find("density") != std::string::npos || r.error.find("energy") != std::string::npos), r.error);
    BOOST_TEST(std::isfinite(r.final.energy));
    BOOST_TEST(std::isfinite(r.final.momentum[0]));
    // Initial, t = 0.01 and the state the failing step started from — finite (no NaN), though
    // it may already hold the non-physical value the error names (the corrector's result is
    // first seen by the next step's Rhs evaluation).
    const auto file = io::read_output(out.string());
    BOOST_TEST(file.snapshots.size() >= 3u);
    for (double v : file.snapshots.back().density) BOOST_TEST_REQUIRE(std::isfinite(v));
    for (double v : file.snapshots.back().position) BOOST_TEST_REQUIRE(std::isfinite(v));
    std::filesystem::remove(out);
    std::filesystem::remove(std::filesystem::path(out).replace_extension(".xmf"));
  }
}

// Strong shock (p_L/p_R = 1e6, `sphark bench stability --parts strong`): from the raw pressure
// step the first cold particle's energy goes negative in the first step, for every integrator —
// a property of (8), not of the time-stepping. It stops with the documented error; with
// particles.smooth_interfaces (the case file's setting) the same run stays physical.
BOOST_AUTO_TEST_CASE(strong_shock_needs_the_resolved_step) {
  const std::string path = testing::source_path("cases/strong_shock_1d.toml");
  const std::vector<std::string> common = {"particles.count=200", "output.times=[0.05]"};
  auto with = [&](std::vector<std::string> extra) {
    extra.insert(extra.begin(), common.begin(), common.end());
    return bench::run_case(load_scene(path, extra));
  };
  for (const char* method : {"integrator.method=rk2", "integrator.method=cvode"}) {
    const auto raw = with({method, "particles.smooth_interfaces=false"});
    BOOST_TEST(raw.failed, method);
    BOOST_TEST(raw.error.find("internal energy") != std::string::npos, raw.error);
    BOOST_TEST(raw.error.find("particle id ") != std::string::npos, raw.error);
    const auto smooth = with({method});
    BOOST_TEST(!smooth.failed, smooth.error);
    BOOST_TEST(bench::physical_state(smooth));
  }
}

BOOST_AUTO_TEST_SUITE_END()
