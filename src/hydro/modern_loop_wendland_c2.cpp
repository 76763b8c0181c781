// The modern scheme's pair sums with the wendland_c2 kernel (modern_traversal.hpp).
#include "modern_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::modern::make<sphark::WendlandC2>(const sphark::PhysicsParameters&);
