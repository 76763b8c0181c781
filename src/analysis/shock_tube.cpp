#include "sphark/analysis/shock_tube.hpp"

#include <cmath>

namespace sphark::analysis {

ShockTube shock_tube_of(const Scene& scene) {
  if (scene.regions.size() != 2)
    throw CaseError("a shock tube needs exactly 2 regions, the case has " + std::to_string(scene.regions.size()));
  const Region* a = &scene.regions[0];
  const Region* b = &scene.regions[1];
  if (a->min[0] > b->min[0]) std::swap(a, b);
  if (std::abs(a->max[0] - b->min[0]) > 1e-12 * (scene.domain_max[0] - scene.domain_min[0]))
    throw CaseError("the two regions do not meet at one plane x = x0");
  if (scene.eos_kind != EquationOfState::Kind::ideal_gas)
    throw CaseError("the exact Riemann solution is that of an ideal gas; the case has eos.kind = \"" +
                    std::string(eos_kind_name(scene.eos_kind)) + "\"");
  ShockTube st;
  st.x0 = a->max[0];
  st.gamma = scene.gamma;
  st.eos = scene.eos();
  st.left = {a->state.density, a->state.velocity[0], a->state.pressure};
  st.right = {b->state.density, b->state.velocity[0], b->state.pressure};
  st.solution = solve_riemann(st.left, st.right, st.gamma);
  return st;
}

std::pair<double, double> default_window(const Scene& scene, double x0) {
  const double quarter = 0.25 * (scene.domain_max[0] - scene.domain_min[0]);
  return {x0 - quarter, x0 + quarter};
}

L1Errors l1_errors_of_state(const ShockTube& tube, const StateLayout& l, std::span<const double> state, double t,
                            double window_min, double window_max) {
  const ConstStateView y(state.data(), l);
  std::vector<double> x(l.n), u(l.n), rho(l.n), p(l.n);
  for (std::size_t i = 0; i < l.n; ++i) {
    x[i] = y.x(i, 0);
    u[i] = y.u(i, 0);
    rho[i] = y.rho(i);
    p[i] = tube.eos.pressure(rho[i], y.e(i));  // (10)
  }
  return l1_errors(tube.solution, tube.x0, t, x, rho, p, u, window_min, window_max);
}

}  // namespace sphark::analysis
