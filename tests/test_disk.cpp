// The matter–vacuum boundary of SPEC §2.5: the halo potential (27), the [external] and [disk]
// keys, the disk set-up (setup.hpp make_disk) and the galactic disk of
// cases/galactic_disk_2d.toml in rotational equilibrium.
//
// The dynamic tests run the case at particles.count = 4000 instead of 8000 (h scales as
// N^(-1/2): h/L = 0.10 instead of 0.07) so that the file stays within ~10 s. The properties
// checked hold at any resolution, and are harder to meet at the coarser one: angular momentum
// is conserved by the central pair and halo forces for any N (only the time-stepping breaks
// it, and the step is ∝ h, so a coarser disk takes larger steps: measured |ΔL_z/L_z| 1.4e-3 at
// N = 2000, 2e-4 at N = 8000); the equilibrium is built from the discrete forces of whatever
// lattice is placed, and the shear viscosity that slowly moves mass inwards is ∝ h. They run
// the same three rotation periods at r = L as the full case.
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "sphark/config.hpp"
#include "sphark/external_force.hpp"
#include "sphark/integrate/integrator.hpp"
#include "sphark/setup.hpp"
#include "support.hpp"

using namespace sphark;

namespace {

const std::string disk_case = testing::source_path("cases/galactic_disk_2d.toml");

// Composite Simpson rule of f on [a, b] with n (even) intervals.
template <class F>
double simpson(F f, double a, double b, int n) {
  const double dx = (b - a) / n;
  double s = f(a) + f(b);
  for (int k = 1; k < n; ++k) s += (k % 2 ? 4.0 : 2.0) * f(a + k * dx);
  return s * dx / 3.0;
}

struct DiskState {
  std::vector<double> y, mass;
  std::size_t n = 0;
  double x(std::size_t i) const { return y[2 * i]; }
  double yy(std::size_t i) const { return y[2 * i + 1]; }
  double vx(std::size_t i) const { return y[2 * n + 2 * i]; }
  double vy(std::size_t i) const { return y[2 * n + 2 * i + 1]; }
  double rho(std::size_t i) const { return y[4 * n + i]; }
  double r(std::size_t i) const { return std::hypot(x(i), yy(i)); }
  double speed(std::size_t i) const { return std::hypot(vx(i), vy(i)); }
  double angular_momentum() const {
    double l = 0.0;
    for (std::size_t i = 0; i < n; ++i) l += mass[i] * (x(i) * vy(i) - yy(i) * vx(i));
    return l;
  }
  double max_speed() const {
    double v = 0.0;
    for (std::size_t i = 0; i < n; ++i) v = std::max(v, speed(i));
    return v;
  }
  double mean_radius() const {
    double s = 0.0;
    for (std::size_t i = 0; i < n; ++i) s += r(i);
    return s / static_cast<double>(n);
  }
  // Azimuthally averaged density in `bins` equal radial bins of [0, r_max).
  std::vector<double> profile(double r_max, int bins) const {
    std::vector<double> sum(bins, 0.0), count(bins, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const int b = static_cast<int>(r(i) / r_max * bins);
      if (b < bins) {
        sum[b] += rho(i);
        count[b] += 1.0;
      }
    }
    for (int b = 0; b < bins; ++b) sum[b] = count[b] > 0 ? sum[b] / count[b] : 0.0;
    return sum;
  }
};

DiskState state_of(std::span<const double> y, const std::vector<double>& mass) {
  return {std::vector<double>(y.begin(), y.end()), mass, mass.size()};
}

// The case at 4000 particles (see the file comment).
Scene small_disk(std::vector<std::string> extra = {}) {
  extra.insert(extra.begin(), "particles.count=4000");
  return load_scene(disk_case, extra);
}

// Rotation period at r = L of the set-up: 2πL / (mean v_φ of the particles near r = L).
double period_at_scale(const DiskState& s, double L) {
  double v = 0.0, k = 0.0;
  for (std::size_t i = 0; i < s.n; ++i)
    if (std::abs(s.r(i) - L) < 0.1 * L) {
      v += s.speed(i);
      k += 1.0;
    }
  return 2.0 * std::numbers::pi * L / (v / k);
}

std::string case_with(const std::string& disk_and_external) {
  return "dimension = 2\n[domain]\nmin = [-3.0, -3.0]\nmax = [3.0, 3.0]\n" + disk_and_external +
         "\n[particles]\ncount = 500\n[output]\ntimes = [1.0]\n";
}

const std::string good_disk =
    "[disk]\nrho0 = 1.0\nscale = 1.0\nradius = 2.0\ninitial_pressure = \"isothermal\"\nsound_speed = 0.3\n";

void check_error(const std::string& text, const std::vector<std::string>& needles) {
  try {
    parse_scene(text, "case.toml");
    BOOST_ERROR("no error for:\n" << text);
  } catch (const CaseError& e) {
    const std::string what = e.what();
    for (const auto& needle : needles) BOOST_TEST(what.find(needle) != std::string::npos, what << " | " << needle);
  }
}

}  // namespace

BOOST_AUTO_TEST_SUITE(disk)

// (27): M(r) = ∫_0^r 4π s² ρ_h(s) ds, with ρ_h = ρ_h0 / (1 + (s/a)²); both sides of the series
// switch (s = 0.05) and far out.
BOOST_AUTO_TEST_CASE(halo_mass_is_the_integral_of_its_density) {
  HaloPotential halo{.rho0 = 0.37, .a = 1.5, .G = 2.0, .centre = {}};
  for (double r : {0.01, 0.07, 0.074, 0.076, 0.3, 1.5, 4.0, 30.0}) {
    const double integral = simpson(
        [&](double s) { return 4.0 * std::numbers::pi * s * s * halo.rho0 / (1.0 + (s / halo.a) * (s / halo.a)); }, 0.0,
        r, 2000);
    BOOST_TEST(halo.mass(r) == integral, boost::test_tools::tolerance(1e-10));
  }
}

// The acceleration is −dΦ_h/dr of the SPEC's potential (27), by a central difference.
BOOST_AUTO_TEST_CASE(halo_acceleration_is_minus_the_potential_gradient) {
  HaloPotential halo{.rho0 = 0.37, .a = 1.5, .G = 2.0, .centre = {0.5, -0.25, 0.0}};
  for (double r : {0.03, 0.0749, 0.0751, 0.4, 1.5, 3.0, 20.0}) {
    const double d = 1e-5 * r;
    const double minus_gradient = -(halo.potential(r + d) - halo.potential(r - d)) / (2.0 * d);
    BOOST_TEST(halo.acceleration_over_r(r) * r == minus_gradient, boost::test_tools::tolerance(1e-7));
  }
  // And ExternalForce applies it about the centre, pointing inwards, with the uniform part added.
  ExternalForce f;
  f.halo_enabled = true;
  f.halo = halo;
  f.uniform_enabled = true;
  f.uniform = {0.0, -1.0, 0.0};
  const double x[2] = {0.5 + 0.6, -0.25 + 0.8};  // r = 1 from the centre
  double a[2] = {0.0, 0.0};
  f.add<2>(x, a);
  const double g = halo.G * halo.mass(1.0);  // G M / r² at r = 1
  BOOST_TEST(a[0] == -g * 0.6, boost::test_tools::tolerance(1e-12));
  BOOST_TEST(a[1] == -g * 0.8 - 1.0, boost::test_tools::tolerance(1e-12));
  // Finite at the centre.
  double a0[2] = {0.0, 0.0};
  const double c[2] = {0.5, -0.25};
  f.add<2>(c, a0);
  BOOST_TEST(a0[0] == 0.0);
}

BOOST_AUTO_TEST_CASE(external_keys_reach_the_physics_parameters) {
  const Scene s = parse_scene(case_with(good_disk + "[external]\nuniform = [0.0, -1.0]\n[external.halo]\nrho0 = 0.5\n"
                                                    "a = 2.0\nG = 3.0\ncentre = [0.1, 0.2]\n"),
                              "case.toml");
  BOOST_TEST(s.external.uniform_enabled);
  BOOST_TEST(s.external.uniform[1] == -1.0);
  BOOST_TEST(s.external.halo_enabled);
  const auto p = physics_parameters(s, 0.1);
  BOOST_TEST(p.external.halo.rho0 == 0.5);
  BOOST_TEST(p.external.halo.a == 2.0);
  BOOST_TEST(p.external.halo.G == 3.0);
  BOOST_TEST(p.external.halo.centre[1] == 0.2);
  // G defaults to 1, the centre to the origin; no [external], no force.
  const Scene d = parse_scene(case_with(good_disk + "[external.halo]\nrho0 = 0.5\na = 2.0\n"), "case.toml");
  BOOST_TEST(d.external.halo.G == 1.0);
  BOOST_TEST(!d.external.uniform_enabled);
  BOOST_TEST(!physics_parameters(parse_scene(case_with(good_disk), "case.toml"), 0.1).external.any());
  // Parsing the stored case text again gives the same scene.
  const Scene again = parse_scene(s.case_text, "case.toml");
  BOOST_TEST(again.external.halo.a == 2.0);
  BOOST_TEST(again.disk.has_value());
}

BOOST_AUTO_TEST_CASE(bad_external_and_disk_keys_are_reported) {
  check_error(case_with(good_disk + "[external.halo]\nrho0 = 0.5\na = 0.0\n"), {"case.toml:", "external.halo.a = 0.0", "must be > 0"});
  check_error(case_with(good_disk + "[external.halo]\nrho0 = -1.0\na = 1.0\n"), {"external.halo.rho0", "must be >= 0"});
  check_error(case_with(good_disk + "[external.halo]\nrho0 = 1.0\na = 1.0\nG = 0\n"), {"external.halo.G = 0", "must be > 0"});
  check_error(case_with(good_disk + "[external.halo]\nrho0 = 1.0\n"), {"external.halo.a: missing required key"});
  check_error(case_with(good_disk + "[external]\nuniform = [0.0, -1.0, 0.0]\n"),
              {"external.uniform", "must have 2 components (dimension = 2), not 3"});
  check_error(case_with(good_disk + "[external.halo]\nrho0 = 1.0\na = 1.0\ncentre = [0.0]\n"),
              {"external.halo.centre", "must have 2 components"});
  check_error(case_with(good_disk + "[external.halo]\nrho0 = 1.0\na = 1.0\ncore = 2.0\n"),
              {"external.halo.core", "unknown key"});
  check_error(case_with(good_disk + "[[regions]]\nmin = [0.0, 0.0]\nmax = [1.0, 1.0]\ndensity = 1.0\npressure = 1.0\n"),
              {"regions", "give either [[regions]] or [disk], not both"});
  std::string no_cs = good_disk;
  no_cs.erase(no_cs.find("sound_speed"));
  check_error(case_with(no_cs), {"disk.initial_pressure = \"isothermal\"", "needs disk.sound_speed"});
  check_error(case_with(good_disk + "K = 1.0\n"), {"disk.K = 1.0", "only for initial_pressure = \"polytropic\""});
  std::string bad_eos = good_disk;
  bad_eos.replace(bad_eos.find("isothermal"), 10, "adiabatic");
  check_error(case_with(bad_eos), {"unknown initial pressure profile", "\"isothermal\", \"polytropic\""});
  std::string no_radius = good_disk;
  no_radius.erase(no_radius.find("radius"), no_radius.find("initial_pressure") - no_radius.find("radius"));
  check_error(case_with(no_radius), {"disk.radius: missing required key"});
  std::string one_d = case_with(good_disk);
  one_d.replace(0, 13, "dimension = 1");
  one_d.replace(one_d.find("[-3.0, -3.0]"), 12, "[-3.0]");
  one_d.replace(one_d.find("[3.0, 3.0]"), 10, "[3.0]");
  check_error(one_d, {"disk", "needs dimension = 2"});
}

// Equal masses that add up to M(R) = 2π ∫_0^R ρ r dr exactly, N particles exactly, all inside R,
// density the summation density ≈ (28) in the interior, h from the spacing at the edge.
BOOST_AUTO_TEST_CASE(set_up_places_equal_masses_on_rings) {
  const Scene s = load_scene(disk_case);
  const auto ic = make_initial_conditions(s);
  const std::size_t n = s.particle_count;
  BOOST_TEST_REQUIRE(ic.constants.mass.size() == n);
  const double R = s.disk->radius, L = s.disk->scale;
  const double total = simpson([&](double r) { return 2.0 * std::numbers::pi * r / std::cosh(r / L); }, 0.0, R, 4000);
  double sum = 0.0;
  for (double m : ic.constants.mass) {
    BOOST_TEST(m == ic.constants.mass.front());
    sum += m;
  }
  BOOST_TEST(sum == total, boost::test_tools::tolerance(1e-9));
  const DiskState d = state_of(ic.state, ic.constants.mass);
  double r_max = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    r_max = std::max(r_max, d.r(i));
    if (d.r(i) < R - 2.0 * ic.parameters.h)
      worst = std::max(worst, std::abs(d.rho(i) * std::cosh(d.r(i) / L) - 1.0));
  }
  BOOST_TEST(r_max < R);
  BOOST_TEST_MESSAGE("summation density vs (28) inside R - 2h: max relative difference " << worst);
  BOOST_TEST(worst < 0.05);  // kernel smoothing of the profile (h = 0.07 L) and the ring lattice
  BOOST_TEST(ic.spacing == std::sqrt(sum / double(n) * std::cosh(R / L)), boost::test_tools::tolerance(1e-12));
  BOOST_TEST(ic.parameters.h == s.h_factor * ic.spacing);
  BOOST_TEST(ic.parameters.external.halo_enabled);
}

// initial_pressure = "polytropic": p = K ρ^γ at every particle, E from (10); circular velocities, finite.
BOOST_AUTO_TEST_CASE(polytropic_disk_sets_pressure_from_k) {
  const std::string text = case_with(
      "[disk]\nrho0 = 1.0\nscale = 1.0\nradius = 2.0\ninitial_pressure = \"polytropic\"\nK = 0.04\n"
      "[external.halo]\nrho0 = 0.37\na = 1.0\n");
  const Scene s = parse_scene(text, "case.toml");
  BOOST_TEST((s.disk->initial_pressure == DiskPressure::polytropic));
  const auto ic = make_initial_conditions(s);
  const DiskState d = state_of(ic.state, ic.constants.mass);
  BOOST_TEST_REQUIRE(d.n == 500u);
  for (std::size_t i = 0; i < d.n; ++i) {
    const double e = ic.state[5 * d.n + i];
    BOOST_TEST((s.gamma - 1.0) * d.rho(i) * e == 0.04 * std::pow(d.rho(i), s.gamma), boost::test_tools::tolerance(1e-12));
    const double radial = d.x(i) * d.vx(i) + d.yy(i) * d.vy(i);
    BOOST_TEST(std::abs(radial) <= 1e-12 * (d.r(i) * d.speed(i) + 1e-300));
    BOOST_TEST(std::isfinite(d.speed(i)));
  }
}

// Three rotation periods at r = L with rk2 at the default Courant number: L_z conserved to
// 1e-3, mass exact, no NaN, speeds bounded, the density inside 0.7 R kept within 10%.
BOOST_AUTO_TEST_CASE(disk_stays_in_equilibrium_for_three_rotations) {
  const Scene s = small_disk();
  BOOST_TEST((s.integrator.method == IntegratorMethod::rk2));
  BOOST_TEST(s.integrator.courant_number == IntegratorSettings{}.courant_number);
  const auto ic = make_initial_conditions(s);
  auto sys = make_system(ic.parameters, ic.constants);
  auto in = make_integrator(s.integrator, *sys, ic.state);
  const DiskState d0 = state_of(in->state(), ic.constants.mass);
  const double T = period_at_scale(d0, s.disk->scale), t_end = 3.0 * T;
  BOOST_TEST_MESSAGE("period at r = L: " << T);
  const double L0 = d0.angular_momentum(), v0 = d0.max_speed();
  double v_max = 0.0;
  while (in->time() < t_end) {
    in->step(t_end);
    for (double v : in->state()) BOOST_REQUIRE(std::isfinite(v));
    v_max = std::max(v_max, state_of(in->state(), ic.constants.mass).max_speed());
  }
  const DiskState d1 = state_of(in->state(), ic.constants.mass);
  const double dL = std::abs(d1.angular_momentum() / L0 - 1.0);
  BOOST_TEST_MESSAGE("steps " << in->counters().steps << ", |ΔL_z/L_z| = " << dL << ", max speed " << v_max
                              << " (initial " << v0 << ")");
  BOOST_TEST(dL < 1e-3);
  BOOST_TEST(v_max < 3.0 * v0);
  const double r_in = 0.7 * s.disk->radius;
  const auto p0 = d0.profile(r_in, 7), p1 = d1.profile(r_in, 7);
  for (int b = 0; b < 7; ++b) {
    BOOST_TEST_MESSAGE("r in [" << b * r_in / 7 << ", " << (b + 1) * r_in / 7 << "): " << p0[b] << " -> " << p1[b]);
    BOOST_TEST(std::abs(p1[b] / p0[b] - 1.0) < 0.1);
  }
}

// The same disk without the halo: nothing holds the rotation and the pressure, and within one
// rotation period the disk flies apart (mean radius up by more than half), while with the
// halo it stays (mean radius up by a few percent, the edge expanding into vacuum): the force
// term is what holds it.
BOOST_AUTO_TEST_CASE(without_the_halo_the_disk_flies_apart) {
  const Scene s = small_disk();
  const auto ic = make_initial_conditions(s);
  const DiskState d0 = state_of(ic.state, ic.constants.mass);
  const double T = period_at_scale(d0, s.disk->scale);
  double grown[2];
  for (int with_halo = 0; with_halo < 2; ++with_halo) {
    PhysicsParameters p = ic.parameters;
    if (!with_halo) p.external = ExternalForce{};
    auto sys = make_system(p, ic.constants);
    auto in = make_integrator(s.integrator, *sys, ic.state);
    while (in->time() < T) in->step(T);
    grown[with_halo] = state_of(in->state(), ic.constants.mass).mean_radius() / d0.mean_radius() - 1.0;
  }
  BOOST_TEST_MESSAGE("mean radius after one period: +" << 100 * grown[0] << "% without the halo, +" << 100 * grown[1]
                                                       << "% with it");
  BOOST_TEST(grown[0] > 0.5);
  BOOST_TEST(std::abs(grown[1]) < 0.1);  // the edge expands into vacuum: a few percent
}

BOOST_AUTO_TEST_SUITE_END()
