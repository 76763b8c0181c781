// The pair sums with the quintic_spline kernel compiled for AVX2 + FMA: pair_traversal.hpp's code under a
// target pragma (see there); pair_loop.cpp calls it only on a CPU that has both. With a
// compiler other than GCC or Clang on x86-64 it is the baseline code again.
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define SPHARK_KERNEL_AVX2 1
#endif
#define SPHARK_KERNEL_ISA avx2
#define SPHARK_PAIR_KERNEL QuinticSpline
#define SPHARK_PAIR_ENTRY make_quintic_spline
#include "pair_traversal.hpp"
