// The derived quantities of the set-up, checked before any particle is placed (setup.hpp,
// plan_setup): every case that cannot give a meaningful run is refused by make_initial_conditions
// with a CaseError naming the keys, before anything large is allocated.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "sphark/config.hpp"
#include "sphark/setup.hpp"
#include "sphark/simulation.hpp"
#include "support.hpp"

using namespace sphark;

namespace {

const std::string tube_1d = testing::source_path("cases/shock_tube_1d.toml");
const std::string tube_2d = testing::source_path("cases/shock_tube_2d.toml");
const std::string disk_2d = testing::source_path("cases/galactic_disk_2d.toml");

// The message of the CaseError make_initial_conditions throws for the case with `sets`
// ("" if it throws none).
std::string refusal(const std::string& file, const std::vector<std::string>& sets) {
  const Scene s = load_scene(file, sets);
  try {
    make_initial_conditions(s);
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}

// A refusal's message: one line holding every needle.
void check_message(const std::string& message, const std::vector<std::string>& needles) {
  BOOST_TEST_INFO("message: " << message);
  BOOST_TEST_REQUIRE(!message.empty(), "no CaseError");
  BOOST_TEST(message.find('\n') == std::string::npos, "one line");
  for (const std::string& n : needles) {
    BOOST_TEST_INFO("message: " << message);
    BOOST_TEST(message.find(n) != std::string::npos, "'" << n << "' missing");
  }
}

void check_refused(const std::string& file, const std::vector<std::string>& sets, const std::vector<std::string>& needles) {
  check_message(refusal(file, sets), needles);
}

std::string toro(int k) { return testing::source_path("cases/toro_" + std::to_string(k) + ".toml"); }

// The message of the CaseError check_consistent_start throws for the case with `sets` ("" if
// it throws none; "warning: " and its text if it returns one).
std::string start_refusal(const std::string& file, const std::vector<std::string>& sets) {
  try {
    const std::string warning = check_consistent_start(load_scene(file, sets));
    return warning.empty() ? "" : "warning: " + warning;
  } catch (const CaseError& e) {
    return e.what();
  }
}

// Refused (not a warning), naming what to set and the needles.
void check_start_refused(const std::string& file, const std::vector<std::string>& sets,
                         const std::vector<std::string>& needles) {
  const std::string message = start_refusal(file, sets);
  BOOST_TEST_INFO("message: " << message);
  BOOST_TEST_REQUIRE(message.rfind("warning: ", 0) != 0, "a warning, not a refusal");
  std::vector<std::string> all = {"particles.smooth_interfaces = true", "sph.scheme = \"modern\"",
                                  "particles.smooth_interfaces = false"};
  all.insert(all.end(), needles.begin(), needles.end());
  check_message(message, all);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(preflight)

// The plan's figures are the set-up's: same spacing, h, particle count and counts per region.
BOOST_AUTO_TEST_CASE(plan_matches_the_set_up) {
  for (const std::string& file : {tube_1d, tube_2d, disk_2d}) {
    BOOST_TEST_CONTEXT(file) {
      const Scene s = load_scene(file, {"particles.count=4000"});
      const SetupPlan plan = plan_setup(s);
      const InitialConditions ic = make_initial_conditions(s);
      BOOST_TEST(plan.spacing == ic.spacing);
      BOOST_TEST(plan.h == ic.parameters.h);
      BOOST_TEST(plan.particles == ic.constants.mass.size());
      BOOST_TEST(plan.bytes == static_cast<double>(plan.particles) * plan.bytes_per_particle);
      BOOST_TEST(plan.first_step > 0.0);
      BOOST_TEST(plan.steps == s.end_time() / plan.first_step);
    }
  }
}

// The first-step estimate is an upper bound of the step the Rhs of the initial state allows:
// so t_end / first_step never overstates the steps (a refusal is never a false alarm).
BOOST_AUTO_TEST_CASE(first_step_is_an_upper_bound) {
  const std::vector<std::vector<std::string>> variants = {
      {}, {"viscosity.alpha=3.0"}, {"external.uniform=[-50.0]"}, {"regions.1.density=0.125"}, {"viscosity.enabled=false"}};
  for (const auto& sets : variants) {
    std::vector<std::string> all = sets;
    all.push_back("particles.count=400");
    const Scene s = load_scene(tube_1d, all);
    const SetupPlan plan = plan_setup(s);
    InitialConditions ic = make_initial_conditions(s);
    auto sys = make_scene_system(s, ic);
    std::vector<double> ydot(sys->state_size());
    BOOST_TEST_REQUIRE(sys->evaluate(0.0, ic.state.data(), ydot.data()) == 0);
    const double actual = s.integrator.courant_number * sys->last_limits().min();
    BOOST_TEST_INFO(all.front());
    BOOST_TEST(actual <= plan.first_step * (1.0 + 1e-12));
  }
}

// A region lighter than one particle of the equal mass: refused with the counts (it used to be
// left empty, every particle on the left, exit 0), in 1D and 2D.
BOOST_AUTO_TEST_CASE(every_region_gets_particles) {
  check_refused(tube_1d, {"regions.1.density=1e-6"},
                {"regions.1 (right)", "density = 1e-06", "no particle", "regions.0 (left) 1000", "regions.1 (right) 0",
                 "particles.count to at least 1000001"});
  check_refused(tube_2d, {"regions.1.density=1e-6", "particles.count=2000"},
                {"regions.1", "less than half a particle along axis", "particles.count"});
  // At a count that gives the light region one particle, the run is accepted and h is h_factor
  // times its spacing: the spacing of the lowest-density region (docs/cases.md).
  const Scene s = load_scene(tube_1d, {"regions.1.density=1e-3"});
  const InitialConditions ic = make_initial_conditions(s);
  BOOST_TEST(ic.spacing == 1.0);  // the right region [0, 1] holds one particle
  BOOST_TEST(ic.parameters.h == s.h_factor * 1.0);
}

BOOST_AUTO_TEST_CASE(pressures_zero_at_rest) {
  check_refused(tube_1d, {"regions.0.pressure=0", "regions.1.pressure=0"},
                {"regions.0.pressure, regions.1.pressure = 0", "unbounded"});
  // Moving gas, an external force or a Monaghan wall can still set a step: not refused here.
  BOOST_TEST(refusal(tube_1d, {"regions.0.pressure=0", "regions.1.pressure=0", "regions.0.velocity=[1.0]"}).empty());
  BOOST_TEST(refusal(tube_1d, {"regions.0.pressure=0", "regions.1.pressure=0", "external.uniform=[-1.0]"}).empty());
}

// Counts whose memory no machine has: refused with both figures before any allocation (the
// set-up used to grow at ~90 MB/s, or spin in the 1D count rounding at 2^63 - 1).
BOOST_AUTO_TEST_CASE(memory_refused_up_front) {
  check_refused(tube_1d, {"particles.count=1000000000000"}, {"particles.count = 1e+12", "bytes", "MemAvailable"});
  check_refused(tube_1d, {"particles.count=9223372036854775807"}, {"particles.count = 9.223e+18", "MemAvailable"});
  check_refused(tube_2d, {"particles.count=4611686018427387904"}, {"particles.count = 4.612e+18", "MemAvailable"});
  check_refused(disk_2d, {"particles.count=1000000000000"}, {"particles.count = 1e+12", "MemAvailable"});
  const SetupPlan plan = plan_setup(load_scene(tube_1d));
  BOOST_TEST(plan.bytes_per_particle > 0.0);
  BOOST_TEST(plan.bytes < plan.available);
}

BOOST_AUTO_TEST_CASE(overflowing_geometry) {
  // The blast's radius in %g (it was printed with std::to_string: "0.000100").
  check_refused(testing::source_path("cases/sedov_2d.toml"), {"blast.radius=0.0001"},
                {"blast.radius = 0.0001:", "no particle within it"});
  check_refused(tube_1d, {"domain.min=[-1e308]", "domain.max=[1e308]"}, {"domain.max, domain.min", "overflows", "axis x"});
  check_refused(disk_2d, {"disk.radius=1000.0"}, {"disk.radius = 1000", "underflows"});
  // Spacing below the resolution of the coordinates: particles would merge.
  check_refused(tube_1d, {"domain.min=[1e6]", "domain.max=[1000002.0]", "regions.0.min=[1e6]", "regions.0.max=[1000001.0]",
                          "regions.1.min=[1000001.0]", "regions.1.max=[1000002.0]", "particles.count=10000000"},
                {"regions.", "lattice spacing", "resolve"});
}

BOOST_AUTO_TEST_CASE(smoothing_length) {
  // A periodic axis narrower than 3 supports: refused before the lattice is placed, in %g.
  check_refused(tube_2d, {"particles.count=300"},
                {"boundary.y = \"periodic\"", "less than 3 kernel supports", "particles.h_factor"});
  check_refused(tube_1d, {"particles.h_factor=1e-320"}, {"particles.h_factor = 1e-320", "not a positive finite normal"});
  check_refused(tube_1d, {"particles.h_factor=0.4"}, {"particles.h_factor = 0.4", "does not reach", "must be > 0.5"});
  check_refused(disk_2d, {"particles.h_factor=0.4"}, {"particles.h_factor = 0.4", "does not reach"});
  // A support over millions of particles (the set-up's inflow zone alone grew for minutes).
  check_refused(testing::source_path("cases/channel_1d.toml"), {"particles.h_factor=1e6"},
                {"particles.h_factor = 1e+06", "neighbours", "more than 1e+05"});
  // A density contrast of 1e6 in 1D: the light region's spacing sets h for the dense one.
  check_refused(tube_1d, {"regions.1.density=1e-6", "particles.count=2000000"}, {"neighbours", "density contrast"});
  for (const std::string& file : {tube_1d, tube_2d, disk_2d}) {
    const SetupPlan plan = plan_setup(load_scene(file));
    BOOST_TEST(plan.neighbours > 2.0);
    BOOST_TEST(plan.neighbours < 200.0);
  }
}

// The inflow zone's particles carry the gas's mass at boundary.inflow.density: too light and they
// are farther apart than the kernel reaches (the run ended "done" with the gas leaked away),
// too dense and they have more neighbours than the gas may, or fill the domain beyond the
// memory. 1D channel: m = 0.01, h = 0.013, support 0.026; m/support = 0.385 is the least.
BOOST_AUTO_TEST_CASE(inflow_zone) {
  const std::string channel = testing::source_path("cases/channel_subsonic_1d.toml");
  check_refused(channel, {"boundary.inflow.density=0.001"},
                {"boundary.inflow.density = 0.001:", "are 10 apart", "beyond the kernel support 0.026", "above m / support^D = 0.3846"});
  check_refused(channel, {"boundary.inflow.density=0.3"}, {"boundary.inflow.density = 0.3:", "beyond the kernel support"});
  // 2.5e4: 4e-7 apart, ~1.3e5 neighbours; the domain then holds 5e6 particles (~1.8 GB: below
  // the memory of any machine that runs the tests, so the neighbour check is the one that speaks).
  check_refused(channel, {"boundary.inflow.density=25000", "boundary.inflow.pressure=15000"},
                {"boundary.inflow.density = 2.5e+04:", "neighbours", "more than 1e+05"});
  check_refused(channel, {"boundary.inflow.density=1e9", "boundary.inflow.pressure=6e8"},
                {"boundary.inflow.density = 1e+09: the domain filled with the inflow's gas", "MemAvailable",
                 "lower boundary.inflow.density"});
  BOOST_TEST(refusal(channel, {"boundary.inflow.density=0.4"}).empty());  // just above the least
}

// Accepted values that made a run practically endless: refused with the estimate of the steps,
// the key to raise and the inputs of the estimate.
BOOST_AUTO_TEST_CASE(steps_against_max_steps) {
  check_refused(tube_1d, {"integrator.courant=1e-320"}, {"integrator.courant = 1e-320"});
  check_refused(tube_1d, {"viscosity.alpha=1e308"}, {"integrator.max_steps = 1e+07", "viscosity.alpha = 1e+308"});
  check_refused(tube_1d, {"external.uniform=[1e308]"}, {"integrator.max_steps", "|external.uniform| = 1e+308"});
  check_refused(tube_1d, {"output.times=[0.01, 1e308]"}, {"integrator.max_steps", "t = 1e+308", "output.times"});
  check_refused(tube_1d, {"integrator.max_steps=10"},
                {"integrator.max_steps = 10:", "needs at least about", "raise integrator.max_steps"});
  check_refused(disk_2d, {"integrator.max_steps=10"}, {"integrator.max_steps = 10:"});
  // The estimate is a lower bound: the case as it stands runs in far fewer than 1e7 steps.
  const SetupPlan plan = plan_setup(load_scene(tube_1d));
  BOOST_TEST(plan.steps > 50.0);
  BOOST_TEST(plan.steps < 1e4);
}

// Every case of cases/ passes the checks unchanged.
BOOST_AUTO_TEST_CASE(every_case_accepted) {
  for (const char* name : {"channel_1d", "channel_2d", "channel_subsonic_1d", "channel_subsonic_2d", "free_boundary_2d",
                           "galactic_disk_2d", "noh_2d", "reentry_1d", "reentry_2d", "sedov_2d", "shock_tube_1d",
                           "shock_tube_2d", "sod_1d", "sound_wave_1d", "strong_shock_1d", "wall_monaghan_1d",
                           "wall_monaghan_2d", "wall_morris_1d", "wall_morris_2d"}) {
    BOOST_TEST_CONTEXT(name) {
      BOOST_CHECK_NO_THROW(plan_setup(load_scene(testing::source_path(std::string("cases/") + name + ".toml"))));
    }
  }
}

// A consistent start (issue 14; setup.hpp check_consistent_start): the paper scheme refuses a
// raw step between regions in contact beyond 1.1 in density or 30 in pressure, naming the key
// (file:line) and what to set; Toro 1, 3 and 4 stopped at step 7, 1 and 1 without it.
BOOST_AUTO_TEST_CASE(raw_steps_refused_up_front) {
  check_start_refused(toro(1), {}, {"toro_1.toml:44: regions.1.density = 0.125:", "regions.0 (left)'s density 1",
                                    "ratio 8, above 1.1"});
  // Both steps beyond their bounds: both figures.
  check_start_refused(toro(1), {"regions.1.pressure=0.01"}, {"ratio 8, above 1.1) and pressure 1 : 0.01 (ratio 100, above 30)"});
  check_start_refused(toro(3), {}, {"toro_3.toml:46: regions.1.pressure = 0.01:", "ratio 1e+05, above 30"});
  check_start_refused(toro(4), {}, {"toro_4.toml:46: regions.1.pressure = 100.0:", "ratio 1e+04, above 30"});
  // An override is named as one; the 2D strip and the 3D bar alike.
  check_start_refused(tube_1d, {"regions.1.density=0.125"}, {"shock_tube_1d.toml (override): regions.1.density = 0.125:"});
  check_start_refused(tube_2d, {"regions.1.density=0.125"}, {"regions.1.density = 0.125:", "ratio 8"});
  check_start_refused(testing::source_path("cases/shock_tube_3d.toml"), {"regions.1.pressure=0.001"}, {"ratio 1000, above 30"});
  // The bounds themselves: 1.1 and 30 pass, just beyond them is refused.
  BOOST_TEST(start_refusal(tube_1d, {"regions.1.density=1.1"}).empty());
  check_start_refused(tube_1d, {"regions.1.density=1.11"}, {"ratio 1.11, above 1.1"});
  BOOST_TEST(start_refusal(tube_1d, {"regions.0.pressure=30.0", "regions.1.pressure=1.0"}).empty());
  check_start_refused(tube_1d, {"regions.0.pressure=31.0", "regions.1.pressure=1.0"}, {"regions.1.pressure = 1.0:", "ratio 31"});
  // The refusal comes with the set-up (Simulation, so `sphark run` and the C API), after its
  // own checks: a region without particles is still refused as that.
  BOOST_CHECK_THROW(Simulation(load_scene(toro(1))), CaseError);
  BOOST_TEST(refusal(tube_1d, {"regions.1.density=1e-6"}).find("no particle") != std::string::npos);
}

// What is not refused: the cases' raw steps (the paper's tube 1 : 0.1 in pressure, toro_5's
// near-equal densities 5.99924 : 5.99242, toro_2's velocity step), every case of cases/, an
// explicit particles.smooth_interfaces (true resolves the step, false runs it raw with a
// warning), the modern scheme, regions not in contact, fields given as expressions.
BOOST_AUTO_TEST_CASE(consistent_starts_accepted) {
  for (const char* name : {"channel_1d", "channel_2d", "channel_subsonic_1d", "channel_subsonic_2d", "free_boundary_2d",
                           "galactic_disk_2d", "gresho_2d", "noh_2d", "reentry_1d", "reentry_2d", "sedov_2d", "sedov_3d",
                           "shock_tube_1d", "shock_tube_2d", "shock_tube_3d", "sod_1d", "sound_wave_1d", "strong_shock_1d",
                           "toro_2", "toro_5", "wall_monaghan_1d", "wall_monaghan_2d", "wall_morris_1d", "wall_morris_2d"}) {
    BOOST_TEST_CONTEXT(name) {
      BOOST_TEST(start_refusal(testing::source_path(std::string("cases/") + name + ".toml"), {}).empty());
    }
  }
  for (int k : {1, 3, 4}) {
    BOOST_TEST_CONTEXT("toro_" << k) {
      BOOST_TEST(start_refusal(toro(k), {"particles.smooth_interfaces=true"}).empty());
      BOOST_TEST(start_refusal(toro(k), {"sph.scheme=\"modern\""}).empty());
      BOOST_TEST(start_refusal(toro(k), {"sph.smoothing_length=\"adaptive\""}).empty());
      const std::string warning = start_refusal(toro(k), {"particles.smooth_interfaces=false"});
      BOOST_TEST(warning.rfind("warning: ", 0) == 0);
      BOOST_TEST(warning.find("as particles.smooth_interfaces = false asks") != std::string::npos);
    }
  }
  // Conductivity alone resolves the pressure steps (Toro 3 and 4 run), not the density step.
  BOOST_TEST(start_refusal(toro(3), {"sph.conductivity=1.0"}).empty());
  check_start_refused(toro(1), {"sph.conductivity=1.0"}, {"regions.1.density = 0.125:"});
  // An explicit false runs: the Simulation is made and keeps the warning for the log.
  const Simulation raw(load_scene(toro(1), {"particles.smooth_interfaces=false", "particles.count=400"}));
  BOOST_TEST(raw.start_warning().find("regions.1.density = 0.125") != std::string::npos);
  BOOST_TEST(Simulation(load_scene(tube_1d, {"particles.count=200"})).start_warning().empty());
  // Regions apart (free surfaces, no step), unless a periodic seam joins them.
  const std::vector<std::string> apart = {"regions.0.max=[-0.1]", "regions.1.min=[0.1]", "regions.1.density=0.125"};
  BOOST_TEST(start_refusal(tube_1d, apart).empty());
  std::vector<std::string> seam = apart;
  seam.push_back("boundary.x=\"periodic\"");
  check_start_refused(tube_1d, seam, {"regions.1.density = 0.125:"});
  // A density given as an expression is not a region step (its mean is not what meets the other).
  BOOST_TEST(start_refusal(tube_1d, {"regions.1.density=\"0.125 + 0 * x\""}).empty());
}

BOOST_AUTO_TEST_SUITE_END()
