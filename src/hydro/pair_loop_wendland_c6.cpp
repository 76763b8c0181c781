// The pair sums with the wendland_c6 kernel, baseline instruction set (pair_traversal.hpp).
#define SPHARK_KERNEL_ISA baseline
#include "pair_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::baseline::make<sphark::WendlandC6>(const sphark::PhysicsParameters&);
