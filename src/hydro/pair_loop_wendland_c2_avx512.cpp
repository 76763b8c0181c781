// The pair sums with the wendland_c2 kernel for AVX-512 (F, VL, DQ; pair_traversal.hpp: a target pragma,
// not -mavx512f; pair_loop.cpp calls it only on a CPU that has them; other compilers or CPUs:
// the baseline code again).
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define SPHARK_KERNEL_AVX512 1
#endif
#define SPHARK_KERNEL_ISA avx512
#include "pair_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::avx512::make<sphark::WendlandC2>(const sphark::PhysicsParameters&);
