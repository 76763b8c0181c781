// sphark's N_Vector operations for the baseline instruction set (state_vector_ops.hpp).
#define SPHARK_VECTOR_ISA baseline
#include "state_vector_ops.hpp"
