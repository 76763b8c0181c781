// The pair sums with the wendland_c2 kernel, baseline instruction set (pair_traversal.hpp).
#define SPHARK_KERNEL_ISA baseline
#define SPHARK_PAIR_KERNEL WendlandC2
#define SPHARK_PAIR_ENTRY make_wendland_c2
#include "pair_traversal.hpp"
