// Boundaries of SPEC §2 on short versions of the cases: walls (Monaghan, Morris) keep every gas
// particle inside at every step and reflect the shock into the exact reflected state; the
// channels keep the inflow state; re-entry keeps the particle count.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <set>

#include "sphark/analysis/riemann.hpp"
#include "sphark/config.hpp"
#include "sphark/setup.hpp"
#include "sphark/simulation.hpp"
#include "support.hpp"

using namespace sphark;

namespace {

// A run of the scene through the simulation loop (sphark run's: a step, then the boundaries'
// actions between steps).
struct Run {
  explicit Run(const Scene& scene) : sim(scene) {}
  Simulation sim;
  const SphSystem& system() const { return sim.system(); }
  double time() const { return sim.time(); }
};

void step(Run& r, double t_stop) { r.sim.step(t_stop); }

template <class F>
void for_each_gas(const Run& r, F f) {
  const SphSystem& sys = r.system();
  const ConstStateView y(r.sim.state().data(), sys.layout());
  for (std::size_t i = 0; i < y.count(); ++i)
    if (sys.is_gas(i)) f(i, y.x(i, 0), y.u(i, 0), y.rho(i), sys.pressure(y.rho(i), y.e(i)), sys.particles().mass[i]);
}

std::size_t gas_count(const Run& r) { return r.system().gas_count(); }

}  // namespace

BOOST_AUTO_TEST_SUITE(boundaries)

struct WallResult {
  long escaped_before_reflection = 0, escaped_after = 0;
  double rho = 0.0, p = 0.0, u = 0.0;  // mean between the reflected shock and the wall
  int n = 0;
  analysis::RiemannSolution incident, reflected;
};

// Runs cases/wall_KIND_1d.toml to t = 1.4, checking every step for gas beyond a wall line,
// and measures the state between the reflected shock and the right wall.
WallResult run_wall(const std::string& kind, const std::vector<std::string>& sets = {}) {
  const Scene scene = load_scene(testing::source_path("cases/wall_" + kind + "_1d.toml"), sets);
  Run r(scene);
  WallResult w;
  // Exact: the incident shock (SPEC §3), then the post-shock state against its mirror image
  // (equivalently Rankine–Hugoniot for the shock reflected from a wall at rest).
  w.incident = analysis::solve_riemann({1.0, 0.0, 1.0}, {1.0, 0.0, 0.1}, scene.gamma);
  const analysis::PrimitiveState post{w.incident.rho_star_right, w.incident.u_star, w.incident.p_star};
  w.reflected = analysis::solve_riemann(post, {post.density, -post.velocity, post.pressure}, scene.gamma);
  const double t_hit = 1.0 / w.incident.right_head_speed;
  // The numerical shock is a few h wide: its front reaches the wall ~4h/S before t_hit.
  const double t_front = t_hit - 4.0 * r.system().h() / w.incident.right_head_speed;
  const double t_end = 1.4;
  while (r.time() < t_end) {
    step(r, t_end);
    long beyond = 0;
    for_each_gas(r, [&](auto, double x, auto...) { beyond += (x < -1.0 || x > 1.0); });
    (r.time() < t_front ? w.escaped_before_reflection : w.escaped_after) += beyond;
  }
  const double x_shock = 1.0 + w.reflected.left_head_speed * (t_end - t_hit);  // left-moving
  // Between the reflected shock (plus 4 h of its smeared width) and the wall (minus 3 h).
  const double h = r.system().h();
  for_each_gas(r, [&](auto, double x, double ux, double rh, double pr, auto) {
    if (x > x_shock + 4 * h && x < 1.0 - 3 * h) {
      w.rho += rh;
      w.p += pr;
      w.u += ux;
      ++w.n;
    }
  });
  w.rho /= w.n;
  w.p /= w.n;
  w.u /= w.n;
  BOOST_TEST_MESSAGE(kind << ": reflected state over " << w.n << " particles: rho " << w.rho << " (exact "
                          << w.reflected.rho_star_left << "), p " << w.p << " (exact " << w.reflected.p_star
                          << "), u " << w.u << "; gas beyond a wall line (particle-steps) before/after the shock "
                          << "reaches the wall: " << w.escaped_before_reflection << " / " << w.escaped_after);
  return w;
}

// What a wall must show (issue 3): no gas particle ever beyond a wall line (every step), and the
// gas between the wall and the reflected shock at rest in the exact reflected state, within the
// bounds given: each kind's measured error times ~2.5, room for another compiler or CPU (the
// details next to a wall are chaotic: FMA or not moves these figures by tenths of a percent),
// while a wall that lets the gas through is far outside them (the literal Morris wall: ρ −8%,
// p −16%, |u| 15% of u*).
struct Bounds {
  double rho, p, u;  // relative to ρ**, p**, and |u| relative to the incident u*
};
void check_holds_and_reflects(const WallResult& w, Bounds b) {
  BOOST_TEST(w.escaped_before_reflection + w.escaped_after == 0);
  BOOST_TEST_REQUIRE(w.n >= 5);
  BOOST_TEST(std::abs(w.rho / w.reflected.rho_star_left - 1.0) < b.rho);
  BOOST_TEST(std::abs(w.p / w.reflected.p_star - 1.0) < b.p);
  BOOST_TEST(std::abs(w.u) < b.u * w.incident.u_star);
}

// SPEC §2.1 and the paper's wall experiment with Monaghan walls: no gas particle ever beyond a
// wall line (checked after every step), and after the shock reflects from the right wall the gas
// between the wall and the reflected shock is at rest in the exact reflected state (measured:
// ρ +0.86%, p +1.93%, |u| 0.1% of u*).
BOOST_AUTO_TEST_CASE(monaghan_wall_holds_the_gas_and_reflects_the_shock) {
  check_holds_and_reflects(run_wall("monaghan"), Bounds{0.02, 0.05, 0.01});
}

// SPEC §2.2, Morris walls as sphark runs them by default ([boundary.morris] mirror = true): the
// sums see each wall particle with the velocity (normal component reversed) and the mass
// density of the gas at its mirror point. No gas particle ever beyond a wall line (every step),
// the exact reflected state (measured: ρ −0.36%, p −0.00%, |u| 0.65% of u*).
BOOST_AUTO_TEST_CASE(morris_wall_holds_the_gas_and_reflects_the_shock) {
  check_holds_and_reflects(run_wall("morris"), Bounds{0.01, 0.01, 0.02});
}

// The same walls as SPEC §2.2 states them literally (mirror = false: u = 0 and the set-up mass
// in the sums): the gas is held, in equilibrium with the wall from the start, until the shock
// reaches the wall; then the reflected shock compresses the gas 4.5-fold and the wall lattice,
// with the mass density of the initial gas, cannot hold it (docs/boundaries.md: measured
// 3670 particle-steps beyond the wall, ρ** −8%, p** −16%). This test pins what happens.
BOOST_AUTO_TEST_CASE(literal_morris_wall_holds_the_gas_until_the_shock_reflects) {
  const WallResult w = run_wall("morris", {"boundary.morris.mirror=false"});
  BOOST_TEST(w.escaped_before_reflection == 0);
  BOOST_TEST(w.escaped_after > 0);  // and then it leaks: what the mirror fixes (measured 3670)
}

struct ChannelResult {
  std::size_t n0 = 0, n_min = 0, n_max = 0;
  double max_drho = 0.0, max_du = 0.0;  // relative, more than 2h from the ends, at the end
  bool ids_unique = true, ids_fresh = true;
  std::size_t new_ids = 0;  // particles created (inflow) or reset (re-entry) during the run
};

// Runs a channel scene to its end, after every step checking the particle count and that ids
// are unique and new particles get ids never used before; the flow is along `axis`.
ChannelResult run_channel(const Scene& scene, int axis = 0) {
  Run r(scene);
  ChannelResult c;
  c.n0 = c.n_min = c.n_max = gas_count(r);
  std::int64_t max_id = 0;
  for (auto id : r.system().particles().id) max_id = std::max(max_id, id);
  std::set<std::int64_t> seen(r.system().particles().id.begin(), r.system().particles().id.end());
  const double t_end = scene.end_time();
  while (r.time() < t_end) {
    step(r, t_end);
    const std::size_t n = gas_count(r);
    c.n_min = std::min(c.n_min, n);
    c.n_max = std::max(c.n_max, n);
    const auto& ids = r.system().particles().id;
    std::set<std::int64_t> now(ids.begin(), ids.end());
    c.ids_unique = c.ids_unique && now.size() == ids.size();
    for (auto id : now)
      if (!seen.count(id)) {
        c.ids_fresh = c.ids_fresh && id > max_id;  // a new particle has a new id
        max_id = std::max(max_id, id);
        seen.insert(id);
        ++c.new_ids;
      }
  }
  const auto& st = scene.regions.front().state;
  const double lo = scene.domain_min[axis], hi = scene.domain_max[axis], h = r.system().h();
  const SphSystem& sys = r.system();
  const ConstStateView y(r.sim.state().data(), sys.layout());
  for (std::size_t i = 0; i < y.count(); ++i) {
    if (!sys.is_gas(i) || y.x(i, axis) < lo + 2 * h || y.x(i, axis) > hi - 2 * h) continue;
    c.max_drho = std::max(c.max_drho, std::abs(y.rho(i) / st.density - 1.0));
    c.max_du = std::max(c.max_du, std::abs(y.u(i, axis) / st.velocity[axis] - 1.0));
  }
  BOOST_TEST_MESSAGE(scene.name << ": count " << c.n0 << " in [" << c.n_min << ", " << c.n_max << "], max |drho| "
                                << c.max_drho << ", max |du| " << c.max_du << ", " << c.new_ids << " new ids");
  return c;
}

ChannelResult run_channel(const std::string& name, const std::vector<std::string>& sets = {}) {
  return run_channel(load_scene(testing::source_path("cases/" + name + ".toml"), sets));
}

// A uniform flow that stays uniform does so to round-off: measured deviations 5e-13 (buffered
// outflow) and 8e-13 (re-entry) after two crossings; 1e-10 leaves a factor 100 for round-off on
// other platforms, while any effect of the boundary itself is ≥ 0.3 (the plain outlet below).
constexpr double uniform_to_round_off = 1e-10;

// SPEC §2.3: uniform supersonic (Mach 2) flow through an inflow and the paper's plain outflow,
// and subsonic (Mach 0.5) flow through a buffered outflow, after two crossings, more than 2h from
// the ends: the supersonic channel within 1e-3 of the inflow state (measured 3.0e-4 in ρ, 5.8e-6
// in u: the plain outlet's small disturbance, which supersonic flow carries out), the buffered
// one to round-off; the count within one inflow layer (one particle in 1D) of the start, ids
// unique and never reused, and particles created (the inflow worked).
BOOST_AUTO_TEST_CASE(channels_keep_the_inflow_state) {
  for (const char* name : {"channel_1d", "channel_subsonic_1d"}) {
    const auto c = run_channel(name);
    const double bound = std::string(name) == "channel_1d" ? 1e-3 : uniform_to_round_off;
    BOOST_TEST(c.max_drho < bound, name);
    BOOST_TEST(c.max_du < bound, name);
    BOOST_TEST(c.n_min + 1 >= c.n0, name);
    BOOST_TEST(c.n_max <= c.n0 + 1, name);
    BOOST_TEST(c.ids_unique);
    BOOST_TEST(c.ids_fresh);
    BOOST_TEST(c.new_ids >= c.n0, name);  // two crossings: at least the whole gas replaced once
  }
}

// Why the buffer: with the paper's plain outflow a subsonic outlet is a free surface and sends
// a rarefaction upstream (measured: ρ 35% below the inflow state, 76 of 200 particles lost by
// t = 8).
BOOST_AUTO_TEST_CASE(plain_outflow_of_a_subsonic_flow_sends_a_rarefaction) {
  const auto c = run_channel("channel_subsonic_1d", {"boundary.outflow.buffer=false"});
  BOOST_TEST(c.max_drho > 0.1);
  BOOST_TEST(c.n_min + 10 < c.n0);
}

// SPEC §2.4: inflow equal to outflow with re-entry and the seam search (26): the count exactly
// constant, the flow uniform to round-off (the seam is invisible), and every particle that
// crossed came back as a new one (new ids: the re-entry reset, not a periodic wrap).
void check_reentry(const ChannelResult& c) {
  BOOST_TEST(c.n_min == c.n0);
  BOOST_TEST(c.n_max == c.n0);
  BOOST_TEST(c.max_drho < uniform_to_round_off);
  BOOST_TEST(c.max_du < uniform_to_round_off);
  BOOST_TEST(c.ids_unique);
  BOOST_TEST(c.ids_fresh);
  BOOST_TEST(c.new_ids > 0u);
}

BOOST_AUTO_TEST_CASE(reentry_keeps_the_count_exactly) { check_reentry(run_channel("reentry_1d")); }

// Flow boundaries on the y axis (the kinds take their axis as a parameter): a strip flowing along
// y, periodic in x, with re-entry and with inflow + buffered outflow, to t = 2 (half a crossing):
// the same invariants as along x. `boundary.y = "reentry"` once passed validation and acted as a
// periodic seam: then no particle would get a new id.
Scene strip_along_y(const std::string& y_sides) {
  const std::string text = std::string("dimension = 2\ngamma = 1.6666666666666667\n[domain]\nmin = [0.0, -1.0]\n") +
                           "max = [0.2, 1.0]\n[boundary]\nx = \"periodic\"\n" + y_sides +
                           "[[regions]]\nmin = [0.0, -1.0]\nmax = [0.2, 1.0]\ndensity = 1.0\npressure = 0.6\n"
                           "velocity = [0.0, 0.5]\n[particles]\ncount = 2000\nh_factor = 1.2\n[output]\ntimes = [2.0]\n";
  return parse_scene(text, "strip_y.toml");
}

BOOST_AUTO_TEST_CASE(flow_boundaries_along_y) {
  {
    const auto c = run_channel(strip_along_y("y = \"reentry\"\n"), 1);
    check_reentry(c);
    // Half a crossing: every particle that started in the upper half left and came back new.
    BOOST_TEST(c.new_ids >= c.n0 / 2 - 20);
  }
  {
    const auto c = run_channel(strip_along_y("y_min = \"inflow\"\ny_max = \"outflow\"\n"
                                             "[boundary.inflow]\ndensity = 1.0\npressure = 0.6\nvelocity = [0.0, 0.5]\n"
                                             "[boundary.outflow]\nbuffer = true\n"),
                               1);
    const std::size_t layer = 14;  // particles per lattice row across the strip (0.2 / Δx)
    BOOST_TEST(c.n_min + layer >= c.n0);
    BOOST_TEST(c.n_max <= c.n0 + layer);
    BOOST_TEST(c.max_drho < uniform_to_round_off);
    BOOST_TEST(c.max_du < uniform_to_round_off);
    BOOST_TEST(c.ids_fresh);
    BOOST_TEST(c.new_ids >= c.n0 / 2 - layer);
  }
}

// The Morris mirror by hand, 2D: a uniform gas (ρ = 1.3, u = (0.3, 0.2)) next to a Morris wall
// at x = 1. After one evaluation each wall particle at depth d > 0 carries in the sums the
// velocity (−0.3, 0.2) — normal component reversed, tangential kept —, one on the wall line
// (0, 0.2), and the mass ρ·V of the gas at its mirror point, V its lattice volume: Δx/2 × the
// tangential spacing, 3/4 of it on the wall line. A Shepard interpolant of a uniform field is that
// field: to round-off (1e-14 of the values).
BOOST_AUTO_TEST_CASE(morris_mirror_by_hand) {
  const Scene scene = parse_scene(
      "dimension = 2\ngamma = 1.4\n[domain]\nmin = [0.0, 0.0]\nmax = [1.0, 0.25]\n[boundary]\nx_max = \"morris\"\n"
      "y = \"periodic\"\n[[regions]]\nmin = [0.0, 0.0]\nmax = [1.0, 0.25]\ndensity = 1.3\npressure = 1.0\n"
      "velocity = [0.3, 0.2]\n[particles]\ncount = 1600\n[output]\ntimes = [0.1]\n",
      "mirror.toml");
  InitialConditions ic = make_initial_conditions(scene);
  const double dx = ic.spacing;
  auto sys = make_scene_system(scene, ic);
  std::vector<double> ydot(sys->state_size());
  BOOST_TEST_REQUIRE(sys->evaluate(0.0, ic.state.data(), ydot.data()) == 0);
  const Halo& halo = sys->halo();
  BOOST_TEST_REQUIRE(halo.size() > 0u);
  const double dy = 0.25 / std::round(0.25 / dx);  // the tangential lattice spacing
  std::size_t layers_seen = 0;
  for (std::size_t k = 0; k < halo.size(); ++k) {
    const double depth = halo.position[2 * k] - 1.0;
    BOOST_TEST_REQUIRE(depth >= 0.0);
    const double un = halo.velocity[2 * k], ut = halo.velocity[2 * k + 1];
    BOOST_TEST(std::abs(ut - 0.2) <= 1e-14, "tangential velocity kept at depth " << depth);
    BOOST_TEST(std::abs(un - (depth > 0.0 ? -0.3 : 0.0)) <= 1e-14, "normal velocity reversed at depth " << depth);
    const double volume = 0.5 * dx * dy * (depth > 0.0 ? 1.0 : 0.75);
    BOOST_TEST(std::abs(halo.mass[k] / (1.3 * volume) - 1.0) <= 1e-13, "mass at depth " << depth);
    layers_seen = std::max(layers_seen, static_cast<std::size_t>(std::lround(depth / (0.5 * dx))) + 1);
  }
  // Enough layers to fill the support 2h = 2.6 Δx at Δx/2 apart: ⌈2h/(Δx/2)⌉ + 1 = 7.
  BOOST_TEST(layers_seen == 7u);
}

// A Morris wall along a tube of two regions (left ρ = 1, p = 1; right ρ = 0.125, p = 0.1; γ =
// 1.4) starts, under each region, from that region's ρ and E = p/((γ − 1) ρ) (10), and its
// particles' set-up masses follow the density: with the left state along the whole wall the
// wall under the thin side pushed that gas off at ten times its pressure (E < 0 at step 21).
// The same values where the wall is one region's: exact.
BOOST_AUTO_TEST_CASE(morris_wall_along_two_regions_starts_from_each) {
  const Scene scene = parse_scene(
      "dimension = 2\ngamma = 1.4\n[domain]\nmin = [-0.5, 0.0]\nmax = [0.5, 0.1]\n[boundary]\nx = \"free\"\n"
      "y = \"morris\"\n[[regions]]\nmin = [-0.5, 0.0]\nmax = [0.0, 0.1]\ndensity = 1.0\npressure = 1.0\n"
      "[[regions]]\nmin = [0.0, 0.0]\nmax = [0.5, 0.1]\ndensity = 0.125\npressure = 0.1\n[particles]\ncount = 2000\n"
      "[output]\ntimes = [0.1]\n",
      "wall_along_regions.toml");
  InitialConditions ic = make_initial_conditions(scene);
  auto sys = make_scene_system(scene, ic);
  const Halo& halo = sys->halo();
  const ConstStateView y(ic.state.data(), sys->layout());
  BOOST_TEST_REQUIRE(y.wall_count() > 0u);
  std::size_t left = 0, right = 0;
  for (std::size_t k = 0, w = 0; k < halo.size(); ++k) {
    if (halo.kind[k] != ParticleKind::morris) continue;
    const bool is_left = halo.position[2 * k] <= 0.0;
    const double rho = is_left ? 1.0 : 0.125, e = (is_left ? 1.0 : 0.1) / (0.4 * rho);
    BOOST_TEST(y.wall_rho(w) == rho, "wall particle at x = " << halo.position[2 * k]);
    BOOST_TEST(std::abs(y.wall_e(w) / e - 1.0) <= 1e-15, "wall particle at x = " << halo.position[2 * k]);
    (is_left ? left : right) += 1;
    ++w;
  }
  BOOST_TEST(left > 0u);
  BOOST_TEST(right > 0u);
}

// The repulsion (25) by hand, 1D: gas at rest with p = 0 (no pressure and no viscous force in the
// sums: only (25) acts) next to a Monaghan wall at x = 1 with D = 2, r0 = 0.01. The last gas
// particle sits r = Δx/2 = 0.005 from the wall particle: a = D [(r0/r)^12 − (r0/r)^6] (x − x_w)/r²
// = 2 (4096 − 64)(−0.005)/0.005² = −1.6128e6, and nothing beyond r0; the force criterion (23) is
// then sqrt(h/|a|) of that particle.
BOOST_AUTO_TEST_CASE(monaghan_repulsion_by_hand) {
  const Scene scene = parse_scene(
      "dimension = 1\ngamma = 1.4\n[domain]\nmin = [0.0]\nmax = [1.0]\n[boundary]\nx_max = \"monaghan\"\n"
      "[boundary.monaghan]\nD = 2.0\nr0 = 0.01\n[[regions]]\nmin = [0.0]\nmax = [1.0]\ndensity = 1.0\npressure = 0.0\n"
      "[particles]\ncount = 100\n[output]\ntimes = [0.1]\n",
      "repulsion.toml");
  InitialConditions ic = make_initial_conditions(scene);
  auto sys = make_scene_system(scene, ic);
  std::vector<double> ydot(sys->state_size());
  BOOST_TEST_REQUIRE(sys->evaluate(0.0, ic.state.data(), ydot.data()) == 0);
  const ConstStateView y(ic.state.data(), sys->layout()), f(ydot.data(), sys->layout());
  const double expected = 2.0 * (4096.0 - 64.0) * (-0.005) / (0.005 * 0.005);
  std::size_t pushed = 0;
  for (std::size_t i = 0; i < y.count(); ++i) {
    if (std::abs(y.x(i, 0) - 0.995) < 1e-12) {
      BOOST_TEST(std::abs(f.u(i, 0) / expected - 1.0) <= 1e-13);  // a few operations: round-off
      ++pushed;
    } else {
      BOOST_TEST(f.u(i, 0) == 0.0, "particle at x = " << y.x(i, 0) << " beyond r0 of the wall");
    }
  }
  BOOST_TEST(pushed == 1u);
  BOOST_TEST(std::abs(sys->last_limits().force_dt / std::sqrt(sys->h() / std::abs(expected)) - 1.0) <= 1e-13);
}

BOOST_AUTO_TEST_SUITE_END()
