// A scene read as a Riemann problem (a shock tube): two gas regions meeting at a plane
// x = x0 normal to the first axis. Used by `sphark compare` and the accuracy tests.
#pragma once

#include <span>
#include <vector>

#include "sphark/analysis/riemann.hpp"
#include "sphark/eos.hpp"
#include "sphark/scene.hpp"
#include "sphark/state.hpp"

namespace sphark::analysis {

struct ShockTube {
  PrimitiveState left, right;  // velocity: the x component
  double x0 = 0.0;
  double gamma = 0.0;
  EquationOfState eos;  // the ideal gas of the case
  RiemannSolution solution;
};

// Throws CaseError when the scene is not two regions side by side along x.
ShockTube shock_tube_of(const Scene& scene);

// Default comparison window: the middle half of the domain around x0, [x0 − L/4, x0 + L/4]
// (L the domain length along x), which keeps out the expansion into vacuum at free ends.
std::pair<double, double> default_window(const Scene& scene, double x0);

// L1 errors (riemann.hpp) of a state in StateLayout order at time t, over the particles with
// window_min <= x <= window_max (every particle of the layout: pass the gas only); p from (10).
L1Errors l1_errors_of_state(const ShockTube& tube, const StateLayout& layout, std::span<const double> state,
                            double t, double window_min, double window_max);

}  // namespace sphark::analysis
