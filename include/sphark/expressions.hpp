// Region fields as expressions (docs/cases.md "Expressions"): `density`, `pressure` and the
// `velocity` components of a [[regions]] table may be strings, muparser expressions of
//   x, y, z   the coordinates (only those of the case's dimension),
//   r         the distance |x − centre| from the region's `centre` (default the origin),
//   t         the time, 0 at set-up,
// with muparser's operators and functions (+ − * / ^, <, ?:, sqrt, ln, sin, ...).
//
// Lattice and masses: the region's lattice is set, as for a number, from its nominal density,
// the mean of the expression over the box (expression_mean, on a midpoint grid); each particle
// then gets ρ_i = ρ(x_i) and the mass m_i = m_region ρ(x_i) / ρ_mean, i.e. ρ(x_i) times its
// lattice cell's volume: the density of the lattice is the expression's, the spacing is one per
// region. A constant expression gives exactly the particles of the same number.
#pragma once

#include <vector>

#include "sphark/eos.hpp"
#include "sphark/scene.hpp"

namespace sphark {

// Sets region.state's fields given as expressions to their nominal values, the mean over the box
// (a midpoint grid of 1024, 64², 16³ points; exactly the value when every sample gives the same
// one), which is what per-region code reads (the lattice spacing, Monaghan's default D). Throws
// CaseError naming the key, the text and the position for a syntax error, an unknown variable,
// or a sample that is not finite, a density <= 0 or a pressure < 0.
void set_nominal_state(Region& region, int dimension);

// Sets, for every particle i of a region with expressions (region_of[i]), the fields given as
// expressions at its position: ρ_i (and m_i scaled by ρ_i / the region's nominal density),
// velocity components, and E_i from (10) with ρ_i and p_i. Particles of other regions are not
// touched. Throws CaseError naming the key, the expression and the particle's position for a
// value that is not finite, ρ ≤ 0 or p < 0.
void apply_region_expressions(const Scene& scene, const EquationOfState& eos, const std::vector<int>& region_of,
                              const std::vector<double>& pos, std::vector<double>& vel, std::vector<double>& rho,
                              std::vector<double>& ene, std::vector<double>& mass);

}  // namespace sphark
