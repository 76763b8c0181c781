// The Rhs compiled for AVX2 + FMA (per-source flags in CMakeLists.txt); rhs.cpp calls it only
// on a CPU that has both. Without those flags (another compiler) it is the baseline code again.
#define SPHARK_KERNEL_ISA avx2
#include "rhs_impl.hpp"

namespace sphark::avx2 {
bool compiled() {
#if defined(__AVX2__) && defined(__FMA__)
  return true;
#else
  return false;
#endif
}
}  // namespace sphark::avx2
