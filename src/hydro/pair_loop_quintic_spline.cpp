// The pair sums with the quintic_spline kernel, baseline instruction set (pair_traversal.hpp).
#define SPHARK_KERNEL_ISA baseline
#define SPHARK_PAIR_KERNEL QuinticSpline
#define SPHARK_PAIR_ENTRY make_quintic_spline
#include "pair_traversal.hpp"
