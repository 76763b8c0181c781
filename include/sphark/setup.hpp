// Set-up: from a Scene to the particles and the initial ODE state.
//
// Lattice and masses. The gas regions (boxes) are filled with one common lattice spacing
//   Δx = (V_gas / N)^(1/D),   V_gas the total volume of the regions, N = particles.count,
// each region with n_a = round(L_a / Δx) particles along axis a (so its lattice fits the
// box exactly, spacing L_a / n_a), at the cell centres min + (i + ½) L_a / n_a. In 1D the
// counts are rounded by largest remainder so that they add up to N exactly; in 2D and 3D the
// total is the nearest lattice (reported). Every particle of a region has mass
//   m = ρ_region · V_region / n_region,
// so regions of different density (Sod: 1 / 0.125) differ in mass, not in spacing; that keeps
// the number of neighbours uniform for a constant h. The smoothing length is the same for
// all particles: h = h_factor · Δx (default h_factor = 1.3).
#pragma once

#include <vector>

#include "sphark/rhs.hpp"
#include "sphark/scene.hpp"

namespace sphark {

struct InitialConditions {
  PhysicsParameters parameters;
  ParticleConstants constants;
  std::vector<double> state;  // StateLayout order
  double spacing = 0.0;       // Δx
};

InitialConditions make_initial_conditions(const Scene& scene);

// PhysicsParameters of a scene for a given smoothing length.
PhysicsParameters physics_parameters(const Scene& scene, double h);

}  // namespace sphark
