// The Rhs compiled for AVX2 + FMA: rhs_impl.hpp's code under a target pragma (see there);
// rhs.cpp calls it only on a CPU that has both. With a compiler other than GCC or Clang on
// x86-64 it is the baseline code again.
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define SPHARK_KERNEL_AVX2 1
#endif
#define SPHARK_KERNEL_ISA avx2
#include "rhs_impl.hpp"

namespace sphark::avx2 {
bool compiled() {
#if defined(SPHARK_KERNEL_AVX2)
  return true;
#else
  return false;
#endif
}
}  // namespace sphark::avx2
