// Boundaries of SPEC §2 as extra particles around the SPH system (DESIGN.md principle 4:
// "particles I update" and "particles I only read").
//
// A scene with walls or flow boundaries gets a BoundarySystem: it holds the plain SPH system
// of all particles (gas + boundary particles, one state, one cell list, one pair loop) and,
// after each evaluation, applies each boundary particle's own law:
//   monaghan  fixed: all derivatives 0; the gas feels the repulsive force (25)
//             F = D [(r0/r)^12 − (r0/r)^6] r_vec/r² for r < r0 (per unit mass, from the wall
//             particle to the gas particle), added here and included in the force
//             criterion (23) of the step;
//   morris    fixed position, zero velocity: dr/dt = du/dt = 0, ρ and E evolve by (7)–(8);
//   inflow    dr/dt = u_in, the state fixed;
//   buffer    dr/dt = u (the state it left the domain with), the state fixed.
// Between steps (update_particle_set): an inflow particle that crosses into the domain
// becomes gas and a new one is created upstream in the zone; a gas particle that crosses a
// plain outlet is removed, one that crosses a buffered outlet becomes a buffer particle,
// removed when it leaves the zone; a particle leaving through a re-entry side comes back at
// the opposite side with the initial state of the region there (a new particle, new id).
// New particles get new ids; ids are never reused.
//
// Geometry: wall and zone lattices continue the gas lattice (spacing Δx of the set-up):
//   Monaghan: along the wall spaced r0/2 (a gas particle between two is within r0 of one);
//   Morris: layers at x_wall, x_wall ∓ Δx, …, covering the kernel support 2h (⌈2h/Δx⌉ + 1);
//   Monaghan: one layer on the wall line;
//   inflow zone and outflow buffer: ⌈2h/Δx⌉ layers (≥ 2h wide) beyond the boundary plane;
// tangentially the lattice of the gas (cell centres of the domain's extent). Wall particles
// carry the initial state of the region next to the wall (zero velocity), mass ρ Δx^D.
#pragma once

#include <memory>

#include "sphark/rhs.hpp"
#include "sphark/scene.hpp"
#include "sphark/setup.hpp"

namespace sphark {

// The system of a scene: a plain SPH system when the scene has no walls or flow boundaries
// (it pays nothing for them), a BoundarySystem otherwise; then ic.state, ic.constants are
// extended by the boundary particles (appended after the gas).
std::unique_ptr<System> make_scene_system(const Scene& scene, InitialConditions& ic);

}  // namespace sphark
