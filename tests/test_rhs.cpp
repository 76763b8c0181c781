// The SPH Rhs against an independent O(n²) evaluation of SPEC (7)–(12), (23)–(25)
// (reference_rhs.hpp): every component of every particle, for every kernel, dimension and
// feature (viscosity, periodic seams, external forces, the isothermal equation of state), with
// wall particles, on one and two threads over several evaluations of the same system; the limits
// (22)–(24) by hand on two and three particles; and SUNDIALS' return-code contract.
//
// Tolerance of the oracle comparisons: 1e-12 of each block's largest magnitude. The two sum the
// same terms in different orders (the production loop evaluates each pair once and adds it to
// both particles, with fused multiply-adds in its AVX2 build); each sum has ≲ 150 terms of at most
// that magnitude, so their round-off is ≲ 150 × 1.1e-16 ≈ 2e-14 of it (measured ≤ 3e-15). A wrong
// term (a factor, a sign, a missing pair) is at least 1e-4 of it on these random clouds.
#include <boost/test/unit_test.hpp>
#include <nvector/nvector_serial.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "reference_rhs.hpp"
#include "sphark/config.hpp"
#include "sphark/integrate/vectors.hpp"
#include "sphark/rhs.hpp"
#include "sphark/setup.hpp"
#include "support.hpp"

using namespace sphark;
using testing::OracleParticle;

namespace {

constexpr double oracle_tolerance = 1e-12;  // see the top

struct Cloud {
  PhysicsParameters params;
  ParticleConstants constants;
  std::vector<double> y;
  StateLayout layout() const { return StateLayout{params.dimension, constants.mass.size(), 0}; }
};

// A jittered lattice in the unit box with random velocities, densities, energies and masses:
// every pair term of (7)–(9) and both branches of (11) are exercised (|u| ~ 0.5, c ~ 1).
Cloud random_cloud(int D, std::size_t per_axis, unsigned seed, bool periodic, KernelKind kernel = KernelKind::cubic_spline,
                   double h_factor = 1.3) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Cloud c;
  c.params.dimension = D;
  c.params.eos = EquationOfState::ideal_gas(1.4);
  c.params.kernel = kernel;
  const double dx = 1.0 / double(per_axis);
  c.params.h = h_factor * dx;
  for (int d = 0; d < D; ++d) {
    c.params.wraps[d] = periodic;
    c.params.domain_min[d] = 0.0;
    c.params.domain_max[d] = 1.0;
  }
  std::size_t n = 1;
  for (int d = 0; d < D; ++d) n *= per_axis;
  const StateLayout l{D, n, 0};
  c.y.assign(l.size(), 0.0);
  const StateView v(c.y.data(), l);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t rest = i;
    for (int d = 0; d < D; ++d) {
      v.x(i, d) = (double(rest % per_axis) + 0.5 + 0.3 * u(rng)) * dx;
      rest /= per_axis;
      v.u(i, d) = 0.5 * u(rng);
    }
    v.rho(i) = 1.0 + 0.5 * u(rng);
    v.e(i) = 1.0 + 0.5 * u(rng);
    c.constants.mass.push_back((1.0 + 0.3 * u(rng)) * std::pow(dx, D));
    c.constants.id.push_back(static_cast<std::int64_t>(i));
  }
  return c;
}

std::vector<double> evaluate(const Cloud& c, int threads = 0) {
  auto sys = make_system(c.params, c.constants);
  sys->set_threads(threads);
  std::vector<double> ydot(c.y.size());
  BOOST_TEST_REQUIRE(sys->evaluate(0.0, c.y.data(), ydot.data()) == 0);
  return ydot;
}

// The state's particles (and a system's halo) as the oracle sees them.
std::vector<OracleParticle> gas_particles(const PhysicsParameters& p, const ParticleConstants& k,
                                          std::span<const double> y, std::size_t n) {
  const ConstStateView v(y.data(), StateLayout{p.dimension, n, 0});
  std::vector<OracleParticle> ps(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < p.dimension; ++d) {
      ps[i].x[d] = v.x(i, d);
      ps[i].u[d] = v.u(i, d);
    }
    ps[i].rho = v.rho(i);
    ps[i].e = v.e(i);
    ps[i].m = k.mass[i];
  }
  return ps;
}

// max |a − b| over a block, and the block's largest magnitude.
struct Deviation {
  double diff = 0.0, scale = 0.0;
  void add(double a, double b) {
    diff = std::max(diff, std::abs(a - b));
    scale = std::max({scale, std::abs(a), std::abs(b)});
  }
  bool ok() const { return diff <= oracle_tolerance * scale; }
};

// The gas derivatives of a state (StateLayout of n particles, plus a wall block) against the
// oracle's first n particles, and the step limits.
void check_gas(const std::string& label, int D, std::size_t n, std::span<const double> ydot, std::span<const double> y,
               const testing::OracleResult& ref, const StepLimits& limits) {
  const ConstStateView f(ydot.data(), StateLayout{D, n, 0});
  const ConstStateView v(y.data(), StateLayout{D, n, 0});
  Deviation dpos, dvel, drho, dene;
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < D; ++d) {
      dpos.add(f.x(i, d), v.u(i, d));  // dr/dt = u
      dvel.add(f.u(i, d), ref.a[i][d]);
    }
    drho.add(f.rho(i), ref.drho[i]);
    dene.add(f.e(i), ref.de[i]);
  }
  BOOST_TEST(dpos.diff == 0.0, label << ": dr/dt != u");
  BOOST_TEST(dvel.ok(), label << ": du/dt (9) differs from the oracle by " << dvel.diff << " of " << dvel.scale);
  BOOST_TEST(drho.ok(), label << ": drho/dt (7) differs from the oracle by " << drho.diff << " of " << drho.scale);
  BOOST_TEST(dene.ok(), label << ": dE/dt (8) differs from the oracle by " << dene.diff << " of " << dene.scale);
  auto rel = [](double a, double b) { return a == b ? 0.0 : std::abs(a - b) / std::max(std::abs(a), std::abs(b)); };
  BOOST_TEST(rel(limits.force_dt, ref.limits.force_dt) <= oracle_tolerance,
             label << ": (23) " << limits.force_dt << " vs oracle " << ref.limits.force_dt);
  BOOST_TEST(rel(limits.signal_dt, ref.limits.signal_dt) <= oracle_tolerance,
             label << ": (24) " << limits.signal_dt << " vs oracle " << ref.limits.signal_dt);
}

void check_cloud_against_oracle(const Cloud& c, const std::string& label, int threads = 1) {
  auto sys = make_system(c.params, c.constants);
  sys->set_threads(threads);
  std::vector<double> ydot(c.y.size());
  BOOST_TEST_REQUIRE(sys->evaluate(0.0, c.y.data(), ydot.data()) == 0);
  const std::size_t n = c.constants.mass.size();
  const auto ref = testing::reference_rhs(c.params, gas_particles(c.params, c.constants, c.y, n));
  check_gas(label, c.params.dimension, n, ydot, c.y, ref, sys->last_limits());
}

std::string describe(const PhysicsParameters& p, const std::string& extra = "") {
  std::ostringstream o;
  o << "D=" << p.dimension << " " << kernel_info(p.kernel).name << (p.viscosity.enabled ? " viscous" : " inviscid")
    << (p.wraps[0] ? " periodic" : " free") << (p.external.uniform_enabled ? " +uniform" : "")
    << (p.external.halo_enabled ? " +halo" : "") << (p.eos.isothermal_gas() ? " isothermal" : "") << extra;
  return o.str();
}

}  // namespace

BOOST_AUTO_TEST_SUITE(rhs)

// Every kernel × dimension × viscosity × periodic seam × external force (none, uniform, the halo
// of (27)), and the isothermal equation of state: the production Rhs equals the oracle.
BOOST_AUTO_TEST_CASE(equals_the_oracle_for_every_kernel_and_feature) {
  int configurations = 0;
  for (int D : {1, 2, 3})
    for (const auto& k : kernel_kinds)
      for (bool viscous : {true, false})
        for (bool periodic : {false, true})
          for (int external = 0; external < 3; ++external) {
            // 3 supports across the periodic box for the quintic's 3h at h = 1.3 Δx: ≥ 12 per axis.
            Cloud c = random_cloud(D, D == 1 ? 120 : D == 2 ? 14 : 12, 100 + D * 17 + configurations, periodic, k.kind);
            c.params.viscosity.enabled = viscous;
            if (external == 1) {
              c.params.external.uniform_enabled = true;
              c.params.external.uniform = {0.3, -0.2, 0.1};
            } else if (external == 2) {
              c.params.external.halo_enabled = true;
              c.params.external.halo = HaloPotential{0.5, 0.3, 1.0, {0.45, 0.5, 0.55}};
            }
            if (external == 0 && !periodic && viscous) c.params.eos = EquationOfState::isothermal(1.4, 0.8);
            check_cloud_against_oracle(c, describe(c.params));
            ++configurations;
          }
  BOOST_TEST(configurations == static_cast<int>(3 * kernel_kinds.size() * 2 * 2 * 3));
}

// Above the size at which the Rhs goes parallel (4096 particles), on 2 threads, over several
// evaluations of the same system as its particles move: from the second evaluation on, the slabs
// are split between the threads by the previous evaluation's measured time, not by counts. Each
// evaluation equals the oracle and is bitwise that of a 1-thread system.
BOOST_AUTO_TEST_CASE(two_threads_over_several_evaluations_equal_the_oracle_and_one_thread) {
  for (int D : {1, 2, 3}) {
    Cloud c = random_cloud(D, D == 1 ? 5000 : D == 2 ? 70 : 17, 30 + D, D != 1);
    auto one = make_system(c.params, c.constants);
    auto two = make_system(c.params, c.constants);
    one->set_threads(1);
    two->set_threads(2);
    const std::size_t n = c.constants.mass.size();
    std::vector<double> f1(c.y.size()), f2(c.y.size());
    for (int evaluation = 0; evaluation < 3; ++evaluation) {
      BOOST_TEST_REQUIRE(one->evaluate(0.0, c.y.data(), f1.data()) == 0);
      BOOST_TEST_REQUIRE(two->evaluate(0.0, c.y.data(), f2.data()) == 0);
      BOOST_TEST(std::memcmp(f1.data(), f2.data(), f1.size() * sizeof(double)) == 0,
                 "D=" << D << " evaluation " << evaluation << ": 1 and 2 threads differ");
      const auto ref = testing::reference_rhs(c.params, gas_particles(c.params, c.constants, c.y, n));
      check_gas("D=" + std::to_string(D) + " 2 threads, evaluation " + std::to_string(evaluation), D, n, f2, c.y, ref,
                two->last_limits());
      // The particles move (an Euler step of 0.2 Δx at most): other cells, another split.
      const double dt = 0.2 * c.params.h / 1.3 / 0.5;
      for (std::size_t i = 0; i < D * n; ++i) c.y[i] += dt * f2[i];
    }
  }
}

// A strip free along x (the layer axis of the pair loop's schedule) and periodic along y with an
// external force, and a periodic square with an odd layer count (the schedule's third phase):
// 2 threads equal the oracle and 1 thread.
BOOST_AUTO_TEST_CASE(strip_and_odd_layer_schedules_equal_the_oracle) {
  for (bool strip : {true, false}) {
    Cloud c = random_cloud(2, 66, 60, true);  // 4356 > 4096: the Rhs goes parallel
    const StateView v(c.y.data(), c.layout());
    if (strip) {
      c.params.wraps = {false, true, false};
      for (std::size_t i = 0; i < v.count(); ++i) v.x(i, 0) *= 10.0;  // x ∈ [0, 10): 126 cells of 2h
      c.params.domain_max = {10.0, 1.0, 0.0};
      c.params.h *= 2.0;
    } else {
      c.params.h = 1.0 / 59.0;  // floor(1 / 2h) = 29 cells on both periodic axes: 29 layers, an odd count
    }
    c.params.external.uniform_enabled = true;
    c.params.external.uniform = {0.5, -0.25, 0.0};
    const auto f1 = evaluate(c, 1);
    const auto f2 = evaluate(c, 2);
    BOOST_TEST(std::memcmp(f1.data(), f2.data(), f1.size() * sizeof(double)) == 0);
    check_cloud_against_oracle(c, strip ? "strip" : "odd layers", 2);
  }
}

// Morris walls (read-only positions, mirrored velocities and masses, ρ and E in the wall block)
// and Monaghan walls (read-only, the repulsion (25)) as neighbours: the gas derivatives, the
// walls' dρ/dt and dE/dt, and the limits equal the oracle's on the same particles, with (24)
// applying to the Morris particles and neither criterion to the Monaghan ones.
BOOST_AUTO_TEST_CASE(with_wall_particles_equals_the_oracle) {
  for (int D : {1, 2}) {
    std::ostringstream text;
    text << "dimension = " << D << "\ngamma = 1.4\n[domain]\nmin = " << (D == 1 ? "[0.0]" : "[0.0, 0.0]")
         << "\nmax = " << (D == 1 ? "[1.0]" : "[1.0, 0.25]") << "\n[boundary]\nx_min = \"morris\"\nx_max = \"monaghan\"\n"
         << (D == 2 ? "y = \"periodic\"\n" : "") << "[boundary.monaghan]\nD = 2.0\nr0 = 0.01\n"
         << "[[regions]]\nmin = " << (D == 1 ? "[0.0]" : "[0.0, 0.0]") << "\nmax = " << (D == 1 ? "[1.0]" : "[1.0, 0.25]")
         << "\ndensity = 1.0\npressure = 1.0\n[particles]\ncount = " << (D == 1 ? 100 : 1600)
         << "\n[output]\ntimes = [0.1]\n";
    const Scene scene = parse_scene(text.str(), "walls.toml");
    InitialConditions ic = make_initial_conditions(scene);
    auto sys = make_scene_system(scene, ic);
    const StateLayout& l = sys->layout();
    BOOST_TEST_REQUIRE(l.n_wall > 0u);
    // Random gas velocities, densities and energies, and evolved Morris ρ and E: every pair term
    // and the mirror are exercised; particles stay in place (the wall geometry stays valid).
    std::mt19937_64 rng(7 + D);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const StateView y(ic.state.data(), l);
    for (std::size_t i = 0; i < l.n; ++i) {
      for (int d = 0; d < D; ++d) y.u(i, d) = 0.3 * u(rng);
      y.rho(i) *= 1.0 + 0.3 * u(rng);
      y.e(i) *= 1.0 + 0.3 * u(rng);
    }
    for (std::size_t k = 0; k < l.n_wall; ++k) {
      y.wall_rho(k) *= 1.0 + 0.3 * u(rng);
      y.wall_e(k) *= 1.0 + 0.3 * u(rng);
    }
    std::vector<double> ydot(l.size());
    BOOST_TEST_REQUIRE(sys->evaluate(0.0, ic.state.data(), ydot.data()) == 0);
    // The oracle's particles: the gas, then the walls as the sums saw them.
    auto ps = gas_particles(sys->parameters(), sys->particles(), ic.state, l.n);
    const Halo& halo = sys->halo();
    std::vector<std::size_t> morris;  // oracle index of each wall-block entry
    for (std::size_t k = 0; k < halo.size(); ++k) {
      OracleParticle w;
      for (int d = 0; d < D; ++d) {
        w.x[d] = halo.position[k * D + d];
        w.u[d] = halo.velocity[k * D + d];
      }
      w.m = halo.mass[k];
      w.rho = halo.density[k];
      w.e = halo.energy[k];
      w.moves = false;
      if (halo.kind[k] == ParticleKind::morris) {
        w.role = OracleParticle::evolving;
        morris.push_back(ps.size());
      } else {
        w.role = OracleParticle::fixed;
        w.monaghan = true;
        w.bounds_signal = false;
      }
      ps.push_back(w);
    }
    BOOST_TEST_REQUIRE(morris.size() == l.n_wall);
    const auto ref = testing::reference_rhs(sys->parameters(), ps, testing::Repulsion{2.0, 0.01});
    const std::string label = "D=" + std::to_string(D) + " walls";
    check_gas(label, D, l.n, ydot, ic.state, ref, sys->last_limits());
    const ConstStateView f(ydot.data(), l);
    Deviation drho, dene;
    for (std::size_t k = 0; k < l.n_wall; ++k) {
      drho.add(f.wall_rho(k), ref.drho[morris[k]]);
      dene.add(f.wall_e(k), ref.de[morris[k]]);
    }
    BOOST_TEST(drho.ok(), label << ": Morris drho/dt (7) differs by " << drho.diff << " of " << drho.scale);
    BOOST_TEST(dene.ok(), label << ": Morris dE/dt (8) differs by " << dene.diff << " of " << dene.scale);
    // The repulsion acted (a gas particle within r0 = 0.01 of the Monaghan wall): the first gas
    // layer sits Δx/2 = 0.005 (1D) inside, so the oracle's (25) is not zero there.
    bool repelled = false;
    for (std::size_t i = 0; i < l.n; ++i) repelled = repelled || std::abs(ps[i].x[0] - 1.0) < 0.01;
    BOOST_TEST(repelled, label << ": no gas particle within r0 of the Monaghan wall (the test lost its point)");
  }
}

// The limits (22)–(24) by hand. Two particles of mass m at rest except for an approach speed v
// along x at distance r < 2h, ρ = 1, p = 1, γ = 1.4 (cubic spline (6), 1D, α = 1, β = 2, ε = 0.01):
//   F = σ_1/h³ · f'(q)/q,  P = 2 p/ρ² + Π,  μ = h (−v) r / (r² + εh²),  Π = (−α c μ + β μ²)/ρ,
//   a = m P F r (each pushed apart), Δt_1 = sqrt(h/|a|), Δt_2 = h/(c + 1.2(α c + β |μ|)).
BOOST_AUTO_TEST_CASE(step_limits_by_hand_on_an_approaching_pair) {
  PhysicsParameters p;
  p.dimension = 1;
  p.eos = EquationOfState::ideal_gas(1.4);
  p.h = 0.1;
  const double m = 0.05, r = 0.13, v = 0.4, rho = 1.0, pressure = 1.0;
  const double e = pressure / (0.4 * rho);
  ParticleConstants k{{m, m}, {0, 1}};
  std::vector<double> y{0.0, r, v, -v, rho, rho, e, e}, ydot(8);  // x, u, ρ, E: i approaches j
  auto sys = make_system(p, k);
  BOOST_TEST_REQUIRE(sys->evaluate(0.0, y.data(), ydot.data()) == 0);
  const double h = p.h, q = r / h, c = std::sqrt(1.4 * pressure / rho);
  const double F = (2.0 / 3.0) / (h * h * h) * (-0.75 * (2.0 - q) * (2.0 - q) / q);  // 1 ≤ q < 2
  const double rij = -r, uij = 2.0 * v;                                         // r_i − r_j, u_i − u_j
  const double mu = h * uij * rij / (rij * rij + 0.01 * h * h);                  // < 0: approaching
  const double Pi = (-1.0 * c * mu + 2.0 * mu * mu) / rho;
  const double a = -m * (2.0 * pressure / (rho * rho) + Pi) * F * rij;          // (9) on i
  BOOST_TEST(std::abs(ydot[2] - a) <= 1e-13 * std::abs(a));  // a handful of operations: round-off
  BOOST_TEST(std::abs(ydot[3] + a) <= 1e-13 * std::abs(a));
  const double dt1 = std::sqrt(h / std::abs(a)), dt2 = h / (c + 1.2 * (c + 2.0 * std::abs(mu)));
  BOOST_TEST(std::abs(sys->last_limits().force_dt / dt1 - 1.0) <= 1e-13);
  BOOST_TEST(std::abs(sys->last_limits().signal_dt / dt2 - 1.0) <= 1e-13);
  BOOST_TEST(cfl_step(sys->last_limits(), 0.3) == 0.3 * std::min(dt1, dt2));
}

// Three particles in a row, the middle one at rest between two at rest (no viscosity acts), in a
// uniform external field g: its pair forces cancel, so a = g exactly and Δt_1 = sqrt(h/|g|);
// the outer ones feel g plus the pair push. A lone particle (no neighbour within 2h) has
// Δt_1 = sqrt(h/|g|) and Δt_2 = h/(c + 1.2 α c): nothing else bounds it.
BOOST_AUTO_TEST_CASE(step_limits_by_hand_with_an_external_force) {
  PhysicsParameters p;
  p.dimension = 1;
  p.eos = EquationOfState::ideal_gas(5.0 / 3.0);
  p.h = 0.1;
  p.external.uniform_enabled = true;
  p.external.uniform = {-2.0, 0.0, 0.0};
  const double e = 1.5;  // p = (γ − 1) ρ E = 1 at ρ = 1; c = sqrt(5/3)
  {
    ParticleConstants k{{0.1, 0.1, 0.1}, {0, 1, 2}};
    std::vector<double> y{-0.12, 0.0, 0.12, 0, 0, 0, 1, 1, 1, e, e, e}, ydot(12);
    auto sys = make_system(p, k);
    BOOST_TEST_REQUIRE(sys->evaluate(0.0, y.data(), ydot.data()) == 0);
    BOOST_TEST(std::abs(ydot[4] - (-2.0)) <= 1e-15);  // the middle one: the pair forces cancel exactly by symmetry, up to round-off
    BOOST_TEST(ydot[3] < -2.0);                       // the left one is pushed further left
    BOOST_TEST(ydot[5] > -2.0);
    const double push = std::abs(ydot[5] + 2.0);
    const double dt1 = std::sqrt(p.h / (2.0 + push));  // the fastest-accelerating particle (the left one)
    BOOST_TEST(std::abs(sys->last_limits().force_dt / dt1 - 1.0) <= 1e-13);
  }
  {
    ParticleConstants k{{0.1}, {0}};
    std::vector<double> y{0.3, 0.0, 1.0, e}, ydot(4);
    auto sys = make_system(p, k);
    BOOST_TEST_REQUIRE(sys->evaluate(0.0, y.data(), ydot.data()) == 0);
    BOOST_TEST(ydot[1] == -2.0);
    BOOST_TEST(sys->last_limits().force_dt == std::sqrt(p.h / 2.0));
    // (24) with μ = 0: h / (c + 1.2 α c), α = 1 (the viscosity's default).
    BOOST_TEST(std::abs(sys->last_limits().signal_dt / (p.h / (2.2 * std::sqrt(5.0 / 3.0))) - 1.0) <= 1e-15);
  }
}

// The equation of state by hand (the oracle uses it too, so it is checked here on its own):
// ideal gas p = (γ − 1) ρ E (10), c = sqrt(γ p / ρ), E(ρ, p) its inverse; isothermal p = c_s² ρ,
// c = c_s, whatever E. Round-off of two or three operations: 1e-15 relative.
BOOST_AUTO_TEST_CASE(equation_of_state_by_hand) {
  const EquationOfState ideal = EquationOfState::ideal_gas(1.4);
  BOOST_TEST(std::abs(ideal.pressure(2.0, 3.0) / (0.4 * 2.0 * 3.0) - 1.0) <= 1e-15);
  BOOST_TEST(std::abs(ideal.sound_speed_of(2.0, 2.4) / std::sqrt(1.4 * 2.4 / 2.0) - 1.0) <= 1e-15);
  BOOST_TEST(std::abs(ideal.sound_speed_squared(2.0, 2.4) / (1.4 * 2.4 / 2.0) - 1.0) <= 1e-15);
  BOOST_TEST(std::abs(ideal.energy(2.0, ideal.pressure(2.0, 3.0)) / 3.0 - 1.0) <= 1e-15);
  const EquationOfState iso = EquationOfState::isothermal(1.4, 0.7);
  BOOST_TEST(std::abs(iso.pressure(2.0, 3.0) / (0.49 * 2.0) - 1.0) <= 1e-15);
  BOOST_TEST(iso.pressure(2.0, 3.0) == iso.pressure(2.0, 30.0));  // no dependence on E
  BOOST_TEST(iso.sound_speed_of(2.0, 0.98) == 0.7);
}

BOOST_AUTO_TEST_CASE(momentum_and_energy_conserved_to_round_off) {
  // Antisymmetric pair terms: Σ m du/dt = 0 and Σ m (u·du/dt + dE/dt) = 0 to round-off of the
  // terms' size (1e-12): a pair added to one particle only, or with the wrong sign, breaks it.
  for (const auto& k : kernel_kinds)
    for (bool periodic : {false, true})
      for (int D : {1, 2, 3}) {
        const Cloud c = random_cloud(D, D == 1 ? 200 : D == 2 ? 24 : 12, 11 + D, periodic, k.kind);
        const auto f = evaluate(c);
        const ConstStateView v(c.y.data(), c.layout()), g(f.data(), c.layout());
        double energy = 0.0, energy_scale = 0.0;
        for (int d = 0; d < D; ++d) {
          double mom = 0.0, scale = 0.0;
          for (std::size_t i = 0; i < v.count(); ++i) {
            mom += c.constants.mass[i] * g.u(i, d);
            scale += std::abs(c.constants.mass[i] * g.u(i, d));
          }
          BOOST_TEST(std::abs(mom) <= 1e-12 * scale, describe(c.params) << " axis " << d << ": Σ m du/dt = " << mom);
        }
        for (std::size_t i = 0; i < v.count(); ++i) {
          double ua = 0.0;
          for (int d = 0; d < D; ++d) ua += v.u(i, d) * g.u(i, d);
          energy += c.constants.mass[i] * (ua + g.e(i));
          energy_scale += c.constants.mass[i] * (std::abs(ua) + std::abs(g.e(i)));
        }
        BOOST_TEST(std::abs(energy) <= 1e-12 * energy_scale, describe(c.params) << ": Σ m (u·du/dt + dE/dt) = " << energy);
      }
}

BOOST_AUTO_TEST_CASE(portable_avx2_and_avx512_kernels_agree) {
  // The AVX2 build compacts candidates with vector compares and permutations and pads the
  // neighbour lists; the portable build does neither. Same pairs, same terms: equal to
  // round-off (FMA contraction and the lanes' summation order differ; 1e-12 of each block's
  // largest entry, measured ~1e-15). The AVX-512 build compacts with vcompresspd but keeps the
  // AVX2 build's 4-lane arithmetic: bitwise its results (docs/performance.md says so). An
  // instruction set this CPU lacks is skipped (and named).
  const std::string best = hydro::pair_loop_isa();
  const bool has_avx2 = best != "baseline", has_avx512 = best == "avx512";
  if (!has_avx512) BOOST_TEST_MESSAGE("no AVX-512 on this CPU: the AVX-512 comparison is skipped");
  if (!has_avx2) BOOST_TEST_MESSAGE("no AVX2 on this CPU: the AVX2 comparison is skipped");
  auto with = [](const char* isa, const Cloud& c) {
    setenv("SPHARK_KERNEL", isa, 1);
    auto r = evaluate(c, 1);
    unsetenv("SPHARK_KERNEL");
    return r;
  };
  for (const auto& k : kernel_kinds)
    for (int D : {1, 2, 3})
      for (bool periodic : {false, true}) {
        const Cloud c = random_cloud(D, D == 1 ? 500 : D == 2 ? 40 : 12, 70 + D, periodic, k.kind);
        const auto portable = with("baseline", c);
        if (has_avx2) {
          const auto avx2 = with("avx2", c);
          Deviation dev;
          for (std::size_t i = 0; i < avx2.size(); ++i) dev.add(avx2[i], portable[i]);
          BOOST_TEST(dev.ok(), describe(c.params) << ": " << dev.diff << " of " << dev.scale);
          if (has_avx512) {
            const auto avx512 = with("avx512", c);
            BOOST_TEST(avx512.size() == avx2.size());
            BOOST_TEST(std::memcmp(avx512.data(), avx2.data(), sizeof(double) * avx2.size()) == 0,
                       describe(c.params) << ": AVX-512 and AVX2 results differ");
          }
        }
      }
  setenv("SPHARK_KERNEL", "sse9", 1);
  BOOST_CHECK_THROW(hydro::pair_loop_isa(), std::invalid_argument);
  unsetenv("SPHARK_KERNEL");
}

BOOST_AUTO_TEST_CASE(unchanged_by_reordering_the_particles) {
  for (int D : {1, 2, 3}) {
    const Cloud c = random_cloud(D, D == 1 ? 300 : D == 2 ? 20 : 12, 20 + D, D == 2);
    const auto f = evaluate(c);
    const std::size_t n = c.constants.mass.size();
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), std::mt19937_64(99));
    Cloud p = c;
    const ConstStateView a(c.y.data(), c.layout());
    const StateView b(p.y.data(), p.layout());
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = perm[k];
      for (int d = 0; d < D; ++d) {
        b.x(k, d) = a.x(i, d);
        b.u(k, d) = a.u(i, d);
      }
      b.rho(k) = a.rho(i);
      b.e(k) = a.e(i);
      p.constants.mass[k] = c.constants.mass[i];
      p.constants.id[k] = c.constants.id[i];
    }
    const auto g = evaluate(p);
    const ConstStateView fa(f.data(), c.layout()), fb(g.data(), p.layout());
    // The same sums in another order: equal to round-off (1e-12 of the block's largest entry).
    Deviation dvel, drho, dene;
    for (std::size_t k = 0; k < n; ++k) {
      for (int d = 0; d < D; ++d) dvel.add(fb.u(k, d), fa.u(perm[k], d));
      drho.add(fb.rho(k), fa.rho(perm[k]));
      dene.add(fb.e(k), fa.e(perm[k]));
    }
    BOOST_TEST(dvel.ok());
    BOOST_TEST(drho.ok());
    BOOST_TEST(dene.ok());
  }
}

BOOST_AUTO_TEST_CASE(uniform_lattice_at_rest_stays_at_rest) {
  // Periodic uniform lattice, uniform state: every force cancels by symmetry (9) in both
  // components (to the round-off of sums of terms ~|a_pair| ≈ 10: 1e-10), and ρ, E do not
  // change (7)–(8) since u_ij = 0 (exactly: every term is 0).
  Cloud c = random_cloud(2, 20, 50, true);
  const StateView v(c.y.data(), c.layout());
  for (std::size_t i = 0; i < v.count(); ++i) {
    v.x(i, 0) = (double(i % 20) + 0.5) / 20;
    v.x(i, 1) = (double(i / 20) + 0.5) / 20;
    v.u(i, 0) = v.u(i, 1) = 0.0;
    v.rho(i) = 1.0;
    v.e(i) = 2.5;
    c.constants.mass[i] = 1.0 / 400;
  }
  const auto f = evaluate(c);
  const ConstStateView g(f.data(), c.layout());
  for (std::size_t i = 0; i < g.count(); ++i) {
    BOOST_TEST(std::abs(g.u(i, 0)) < 1e-10);
    BOOST_TEST(std::abs(g.u(i, 1)) < 1e-10);
    BOOST_TEST(g.rho(i) == 0.0);
    BOOST_TEST(g.e(i) == 0.0);
  }
}

namespace {
// A system whose evaluation throws (an internal error).
class Throwing final : public OdeSystem {
 public:
  int evaluate(double, const double*, double*) override { throw std::runtime_error("internal"); }
  std::size_t state_size() const override { return 4; }
};
}  // namespace

// SUNDIALS' return-code contract: a non-physical state (ρ ≤ 0, E < 0, NaN) is recoverable (> 0)
// and names the lowest such particle; a vector of the wrong length, NULL user data and an
// exception inside the evaluation are fatal (< 0).
BOOST_AUTO_TEST_CASE(return_codes) {
  Cloud c = random_cloud(2, 10, 40, false);
  const StateView v(c.y.data(), c.layout());
  auto sys = make_system(c.params, c.constants);
  StateVectors vectors;
  N_Vector y = N_VMake_Serial(static_cast<sunindextype>(c.y.size()), c.y.data(), vectors.context());
  N_Vector ydot = N_VNew_Serial(static_cast<sunindextype>(c.y.size()), vectors.context());
  BOOST_TEST(sphark::rhs(0.0, y, ydot, static_cast<OdeSystem*>(sys.get())) == 0);
  v.rho(17) = -0.1;
  BOOST_TEST(sphark::rhs(0.5, y, ydot, static_cast<OdeSystem*>(sys.get())) > 0);
  BOOST_TEST_REQUIRE(sys->failure().has_value());
  BOOST_TEST(sys->failure()->particle_id == 17);
  BOOST_TEST(sys->failure()->reason.find("density") != std::string::npos);
  BOOST_TEST(sys->failure()->time == 0.5);
  v.rho(17) = 1.0;
  v.e(3) = -1e-3;
  v.e(9) = -1e-3;
  BOOST_TEST(sphark::rhs(0.5, y, ydot, static_cast<OdeSystem*>(sys.get())) > 0);
  BOOST_TEST(sys->failure()->particle_id == 3);  // the lowest index, whatever the thread count
  BOOST_TEST(sys->failure()->reason.find("energy") != std::string::npos);
  v.e(3) = v.e(9) = 1.0;
  v.u(2, 1) = std::nan("");
  BOOST_TEST(sphark::rhs(0.5, y, ydot, static_cast<OdeSystem*>(sys.get())) > 0);
  BOOST_TEST(sys->failure()->particle_id == 2);
  v.u(2, 1) = 0.0;
  const double x31 = v.x(31, 0);
  v.x(31, 0) = -std::numeric_limits<double>::infinity();
  v.rho(35) = 0.0;
  BOOST_TEST(sphark::rhs(0.5, y, ydot, static_cast<OdeSystem*>(sys.get())) > 0);
  BOOST_TEST(sys->failure()->particle_id == 31);
  BOOST_TEST(sys->failure()->reason.find("position") != std::string::npos);
  v.x(31, 0) = x31;
  BOOST_TEST(sphark::rhs(0.5, y, ydot, static_cast<OdeSystem*>(sys.get())) > 0);
  BOOST_TEST(sys->failure()->particle_id == 35);  // ρ = 0 is not a density
  v.rho(35) = 1.0;
  BOOST_TEST(sphark::rhs(0.5, y, ydot, static_cast<OdeSystem*>(sys.get())) == 0);
  BOOST_TEST(!sys->failure().has_value());  // cleared by a successful evaluation
  N_Vector shorter = N_VNew_Serial(static_cast<sunindextype>(c.y.size() - 1), vectors.context());
  BOOST_TEST(sphark::rhs(0.0, shorter, ydot, static_cast<OdeSystem*>(sys.get())) < 0);
  BOOST_TEST(sphark::rhs(0.0, y, shorter, static_cast<OdeSystem*>(sys.get())) < 0);
  BOOST_TEST(sphark::rhs(0.0, y, ydot, nullptr) < 0);
  Throwing throwing;
  N_Vector four = N_VNew_Serial(4, vectors.context()), four_dot = N_VNew_Serial(4, vectors.context());
  BOOST_TEST(sphark::rhs(0.0, four, four_dot, static_cast<OdeSystem*>(&throwing)) < 0);
  for (N_Vector w : {y, ydot, shorter, four, four_dot}) N_VDestroy(w);
}

BOOST_AUTO_TEST_SUITE_END()
