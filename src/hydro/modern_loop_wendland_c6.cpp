// The modern scheme's pair sums with the wendland_c6 kernel (modern_traversal.hpp).
#include "modern_traversal.hpp"
template std::unique_ptr<sphark::hydro::PairLoop> sphark::hydro::modern::make<sphark::WendlandC6>(const sphark::PhysicsParameters&);
