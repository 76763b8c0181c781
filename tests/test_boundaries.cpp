// Boundaries of SPEC §2 on short versions of the cases: walls (Monaghan, Morris) keep every gas
// particle inside at every step and reflect the shock into the exact reflected state; the
// channels keep the inflow state; re-entry keeps the particle count.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <set>

#include "sphark/analysis/riemann.hpp"
#include "sphark/config.hpp"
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
  double mass0 = 0.0, mass = 0.0;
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
  for_each_gas(r, [&](auto, auto, auto, auto, auto, double m) { w.mass0 += m; });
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
  for_each_gas(r, [&](auto, auto, auto, auto, auto, double m) { w.mass += m; });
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

// What a wall must show (issue 3): no gas particle ever beyond a wall line (every step), mass
// exact, and the gas between the wall and the reflected shock at rest in the exact reflected
// state within 5% (a few h from the shock and the wall; the measured errors are ≤ 2.1%).
void check_holds_and_reflects(const WallResult& w) {
  BOOST_TEST(w.escaped_before_reflection + w.escaped_after == 0);
  BOOST_TEST(w.mass == w.mass0);
  BOOST_TEST_REQUIRE(w.n >= 5);
  BOOST_TEST(std::abs(w.rho / w.reflected.rho_star_left - 1.0) < 0.05);
  BOOST_TEST(std::abs(w.p / w.reflected.p_star - 1.0) < 0.05);
  BOOST_TEST(std::abs(w.u) < 0.05 * w.incident.u_star);  // at rest: 5% of the incident u*
}

// SPEC §2.1 and the paper's wall experiment with Monaghan walls: no gas particle ever beyond a
// wall line (checked after every step), mass exact, and after the shock reflects from the right
// wall the gas between the wall and the reflected shock is at rest in the exact reflected state
// within 5% (measured: ρ +1.0%, p +2.0%, |u| < 0.3% of u*).
BOOST_AUTO_TEST_CASE(monaghan_wall_holds_the_gas_and_reflects_the_shock) {
  check_holds_and_reflects(run_wall("monaghan"));
}

// SPEC §2.2, Morris walls as sphark runs them by default ([boundary.morris] mirror = true): the
// sums see each wall particle with the velocity (normal component reversed) and the mass
// density of the gas at its mirror point. No gas particle ever beyond a wall line (every step),
// mass exact, the exact reflected state within 5% (measured: ρ −0.4%, p −0.0%, |u| 0.6% of u*).
BOOST_AUTO_TEST_CASE(morris_wall_holds_the_gas_and_reflects_the_shock) {
  check_holds_and_reflects(run_wall("morris"));
}

// The same walls as SPEC §2.2 states them literally (mirror = false: u = 0 and the set-up mass
// in the sums): the gas is held, in equilibrium with the wall from the start, until the shock
// reaches the wall; then the reflected shock compresses the gas 4.5-fold and the wall lattice,
// with the mass density of the initial gas, cannot hold it (README "Boundaries": measured
// 3670 particle-steps beyond the wall, ρ** −8%, p** −16%). This test pins what holds.
BOOST_AUTO_TEST_CASE(literal_morris_wall_holds_the_gas_until_the_shock_reflects) {
  const WallResult w = run_wall("morris", {"boundary.morris.mirror=false"});
  BOOST_TEST(w.escaped_before_reflection == 0);
  BOOST_TEST(w.mass == w.mass0);
}

struct ChannelResult {
  std::size_t n0 = 0, n_min = 0, n_max = 0;
  double max_drho = 0.0, max_du = 0.0;  // relative, more than 2h from the ends, at the end
  bool ids_unique = true, ids_fresh = true;
};

// Runs a 1D channel case to its end (two crossings of the domain), after every step checking
// the particle count and that ids are unique and new particles get ids never used before.
ChannelResult run_channel(const std::string& name, const std::vector<std::string>& sets = {}) {
  const Scene scene = load_scene(testing::source_path("cases/" + name + ".toml"), sets);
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
      }
  }
  const auto& st = scene.regions.front().state;
  const double lo = scene.domain_min[0], hi = scene.domain_max[0], h = r.system().h();
  for_each_gas(r, [&](auto, double x, double u, double rho, auto, auto) {
    if (x < lo + 2 * h || x > hi - 2 * h) return;
    c.max_drho = std::max(c.max_drho, std::abs(rho / st.density - 1.0));
    c.max_du = std::max(c.max_du, std::abs(u / st.velocity[0] - 1.0));
  });
  BOOST_TEST_MESSAGE(name << ": count " << c.n0 << " in [" << c.n_min << ", " << c.n_max << "], max |drho| "
                          << c.max_drho << ", max |du| " << c.max_du);
  return c;
}

// SPEC §2.3: uniform supersonic (Mach 2) flow through an inflow and the paper's plain outflow,
// and subsonic (Mach 0.5) flow through a buffered outflow: after two crossings ρ and u within
// 1% of the inflow state more than 2h from the ends (measured: 3e-4 and 1e-12), the count
// within one inflow layer (one particle in 1D) of the start, ids unique and never reused.
BOOST_AUTO_TEST_CASE(channels_keep_the_inflow_state) {
  for (const char* name : {"channel_1d", "channel_subsonic_1d"}) {
    const auto c = run_channel(name);
    BOOST_TEST(c.max_drho < 0.01, name);
    BOOST_TEST(c.max_du < 0.01, name);
    BOOST_TEST(c.n_min + 1 >= c.n0, name);
    BOOST_TEST(c.n_max <= c.n0 + 1, name);
    BOOST_TEST(c.ids_unique);
    BOOST_TEST(c.ids_fresh);
  }
}

// Why the buffer: with the paper's plain outflow a subsonic outlet is a free surface and sends
// a rarefaction upstream (measured: ρ 45% below the inflow state, a quarter of the particles
// lost by t = 8).
BOOST_AUTO_TEST_CASE(plain_outflow_of_a_subsonic_flow_sends_a_rarefaction) {
  const auto c = run_channel("channel_subsonic_1d", {"boundary.outflow.buffer=false"});
  BOOST_TEST(c.max_drho > 0.1);
  BOOST_TEST(c.n_min + 10 < c.n0);
}

// SPEC §2.4: inflow equal to outflow with re-entry and the seam search (26): the count exactly
// constant, the flow uniform to 1% (measured 5e-13: the seam is invisible).
BOOST_AUTO_TEST_CASE(reentry_keeps_the_count_exactly) {
  const auto c = run_channel("reentry_1d");
  BOOST_TEST(c.n_min == c.n0);
  BOOST_TEST(c.n_max == c.n0);
  BOOST_TEST(c.max_drho < 0.01);
  BOOST_TEST(c.max_du < 0.01);
  BOOST_TEST(c.ids_unique);
  BOOST_TEST(c.ids_fresh);
}

BOOST_AUTO_TEST_SUITE_END()
