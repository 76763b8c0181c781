// [initial] file: the gas particles of a run read from an HDF5 file (docs/cases.md "Initial
// conditions from a file"); make_initial_conditions calls this for a scene with scene.initial.
//
// The file (io/initial_file_reader.hpp: a sphark-1 output's snapshot, snapshot 0 by default,
// or the minimal layout) gives the particles: positions, velocities, masses, ids (0 .. n−1 if
// absent) and the state. ρ_i is the file's density, or, if it has none, the SPH summation
// Σ_j m_j W(|x_i − x_j|, h) with the case's kernel and h (the periodic seam included);
// E_i is the file's internal_energy, or (10) from its pressure.
// The smoothing length: particles.h if given; else, for a sphark-1 file, the h of the case it
// stores (so a run from a file of snapshot 0 is the run that wrote it, bit for bit); else
// h = particles.h_factor × (V/n)^(1/D), V the domain's volume. ic.spacing: the stored case's
// spacing, or (V/n)^(1/D).
// Validated like a case: every value finite, mass > 0, density > 0, internal energy and
// pressure >= 0, ids unique, positions inside the domain (on periodic axes wrapped into it);
// a CaseError names the file, the dataset, the particle index and the value.
#pragma once

#include "sphark/setup.hpp"

namespace sphark {

InitialConditions make_file_initial_conditions(const Scene& scene);

}  // namespace sphark
