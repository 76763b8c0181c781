// The modern scheme's pair sums with the cubic_spline kernel (modern_traversal.hpp).
#include "modern_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::modern::make<sphark::CubicSpline>(const sphark::PhysicsParameters&);
