// The modern scheme's pair sums with the cubic_spline kernel for AVX2 + FMA (modern_traversal.hpp and
// pair_isa.hpp: a target pragma; pair_loop.cpp calls it only on a CPU that has it).
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define SPHARK_KERNEL_AVX2 1
#endif
#define SPHARK_KERNEL_ISA avx2
#include "modern_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::avx2::make_modern<sphark::CubicSpline>(const sphark::PhysicsParameters&);
