// The modern scheme's pair sums with the quintic_spline kernel for AVX-512 (F, VL, DQ) (modern_traversal.hpp and
// pair_isa.hpp: a target pragma; pair_loop.cpp calls it only on a CPU that has it).
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define SPHARK_KERNEL_AVX512 1
#endif
#define SPHARK_KERNEL_ISA avx512
#include "modern_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::avx512::make_modern<sphark::QuinticSpline>(const sphark::PhysicsParameters&);
