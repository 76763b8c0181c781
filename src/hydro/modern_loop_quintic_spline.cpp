// The modern scheme's pair sums with the quintic_spline kernel (modern_traversal.hpp).
#include "modern_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::modern::make<sphark::QuinticSpline>(const sphark::PhysicsParameters&);
