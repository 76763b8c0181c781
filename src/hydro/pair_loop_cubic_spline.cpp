// The pair sums with the cubic_spline kernel, baseline instruction set (pair_traversal.hpp).
#define SPHARK_KERNEL_ISA baseline
#include "pair_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::baseline::make<sphark::CubicSpline>(const sphark::PhysicsParameters&);
