// The boundary kinds of SPEC §2, one entry each: the name a case file uses and what the rest of
// sphark needs to know of a kind without knowing its code (config validation, the neighbour
// search, the run's wall check). Each kind's behaviour is one class in src/boundary/
// (boundary.hpp there says what a kind can do); src/boundary/registry.cpp makes them.
//   free      matter–vacuum boundary: nothing (§2.5)
//   periodic  the opposite side continues the domain (both sides)
//   monaghan  solid wall of Monaghan virtual particles with the repulsive force (25) (§2.1)
//   morris    solid wall of Morris particles: fixed layers whose ρ, E evolve (§2.2)
//   inflow    particles enter in the [boundary.inflow] state (§2.3)
//   outflow   particles leave (plain, or through a buffer zone) (§2.3)
//   reentry   inflow equal to outflow: a particle leaving through one side comes back at the
//             other with the initial state, seam search (26) (§2.4; both sides)
// Adding a kind: a BoundaryKind value, its entry in boundary_kinds(), its class in
// src/boundary/ (with its save hook, so that a restart continues it) and one case in
// make_boundary (registry.cpp).
#pragma once

#include <span>
#include <string_view>

#include "sphark/scene.hpp"

namespace sphark {

struct BoundaryKindInfo {
  BoundaryKind kind;
  std::string_view name;     // as in the case file
  bool both_sides;           // must be set on both sides of its axis (periodic, reentry)
  bool wraps;                // the neighbour search wraps across its axis (26)
  bool wall;                 // a solid wall: no gas may pass its line (checked after every step)
  bool needs_object;         // has behaviour (particles, forces or actions): a class in src/boundary/
  std::string_view summary;  // one line, for messages and documentation
};

// Every kind, in the order messages list them.
std::span<const BoundaryKindInfo> boundary_kinds();
const BoundaryKindInfo& boundary_info(BoundaryKind kind);
// The kind named `name` (exact spelling), or null.
const BoundaryKindInfo* find_boundary_kind(std::string_view name);

}  // namespace sphark
