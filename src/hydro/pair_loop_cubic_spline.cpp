// The pair sums with the cubic_spline kernel, baseline instruction set (pair_traversal.hpp).
#define SPHARK_KERNEL_ISA baseline
#define SPHARK_PAIR_KERNEL CubicSpline
#define SPHARK_PAIR_ENTRY make_cubic_spline
#include "pair_traversal.hpp"
