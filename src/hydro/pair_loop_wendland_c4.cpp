// The pair sums with the wendland_c4 kernel, baseline instruction set (pair_traversal.hpp).
#define SPHARK_KERNEL_ISA baseline
#define SPHARK_PAIR_KERNEL WendlandC4
#define SPHARK_PAIR_ENTRY make_wendland_c4
#include "pair_traversal.hpp"
