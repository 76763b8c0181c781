// sphark's N_Vector operations for AVX2 (state_vector_ops.hpp: a target pragma, not -mavx2;
// state_vector.cpp attaches them only on a CPU that has it; other compilers or CPUs: baseline
// code again).
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define SPHARK_VECTOR_AVX2 1
#endif
#define SPHARK_VECTOR_ISA avx2
#include "state_vector_ops.hpp"
