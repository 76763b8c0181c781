// sphark's N_Vector operations for AVX-512 F, VL, DQ with 512-bit vectors
// (state_vector_ops.hpp; attached only on a CPU that has them).
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define SPHARK_VECTOR_AVX512 1
#endif
#define SPHARK_VECTOR_ISA avx512
#include "state_vector_ops.hpp"
