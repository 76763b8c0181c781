// A scene read as a Riemann problem (a shock tube): two gas regions meeting at a plane
// x = x0 normal to the first axis. Used by `sphark compare` and the accuracy tests.
#pragma once

#include <vector>

#include "sphark/analysis/riemann.hpp"
#include "sphark/scene.hpp"

namespace sphark::analysis {

struct ShockTube {
  PrimitiveState left, right;  // velocity: the x component
  double x0 = 0.0;
  double gamma = 0.0;
  RiemannSolution solution;
};

// Throws CaseError when the scene is not two regions side by side along x.
ShockTube shock_tube_of(const Scene& scene);

// Default comparison window: the middle half of the domain around x0, [x0 − L/4, x0 + L/4]
// (L the domain length along x), which keeps out the expansion into vacuum at free ends.
std::pair<double, double> default_window(const Scene& scene, double x0);

}  // namespace sphark::analysis
