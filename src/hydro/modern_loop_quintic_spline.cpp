// The modern scheme's pair sums with the quintic_spline kernel, baseline instruction set (modern_traversal.hpp).
#define SPHARK_KERNEL_ISA baseline
#include "modern_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::baseline::make_modern<sphark::QuinticSpline>(const sphark::PhysicsParameters&);
