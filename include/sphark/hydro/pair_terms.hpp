// The SPH equations of SPEC (7)–(12) as pure functions of one pair of particles.
//
//   (7)  dρ_i/dt = Σ_j m_j (u_i − u_j) · ∇_i W_ij
//   (8)  dE_i/dt = ½ Σ_j m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) (u_i − u_j) · ∇_i W_ij
//   (9)  du_i/dt = − Σ_j m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) ∇_i W_ij
//   (11) Π_ij = (−α c̄_ij μ_ij + β μ_ij²) / ρ̄_ij  if u_ij · r_ij < 0, else 0
//   (12) μ_ij = h u_ij · r_ij / (|r_ij|² + ε h²)
//
// with ∇_i W_ij = F r_ij, F = (1/r) dW/dr of the kernel (kernels/), u_ij = u_i − u_j,
// r_ij = r_i − r_j, c̄ and ρ̄ the means of i and j. (10) (the pressure) is applied once per
// particle by the caller (ParticleFields::pr2, eos.hpp).
//
// Everything a pair contributes follows from four symmetric scalars (PairTerms): i receives
//   dρ_i += m_j fvr   (7),   dE_i += m_j fpvr   (8, before its ½),   du_i −= m_j fp r_ij   (9)
// and j the same with m_i and the sign of ∇W reversed (∇_j W_ji = −∇_i W_ij,
// u_ji · r_ji = u_ij · r_ij): dρ_j += m_i fvr, dE_j += m_i fpvr, du_j += m_i fp r_ij. That
// antisymmetry is why Σ m du/dt and Σ m (u·du/dt + dE/dt) vanish to round-off (DESIGN
// principle 5). The traversal (src/hydro/pair_traversal.hpp) only finds the pairs, calls
// pair_terms and adds those products to the two particles' sums, written out there: how the
// sums are spelled decides which products the compiler fuses (FMA) or packs, and so the last
// bit of the result — a function around the three sums changed that, and the results with it.
//
// These functions are written to vectorise inside the loop over one particle's neighbours
// (no branches: the viscous switch is a blend) and are compiled once per kernel, dimension and
// feature set. The O(n²) test oracle (tests/reference_rhs.hpp) evaluates (7)–(12) separately,
// as plainly as possible, and the Rhs is checked against it.
#pragma once

#include <cmath>

#include "sphark/kernels/radial_kernel.hpp"  // SPHARK_ALWAYS_INLINE

namespace sphark::hydro {

// The fields of one particle that its pairs read, gathered once per evaluation.
template <int D>
struct alignas(D == 2 ? 64 : 16) ParticleFields {
  double v[D];    // velocity u
  double m, rho;  // mass, density
  double pr2;     // p/ρ² with p of the equation of state (10)
  double c;       // sound speed
};

// The scheme's constants, as the pair terms use them.
struct PairConstants {
  double h = 0.0;       // smoothing length (the paper's constant h)
  double alpha = 1.0;   // (11) α
  double beta = 2.0;    // (11) β
  double eps_h2 = 0.0;  // (12) ε h²
};

// r_ij = r_i − r_j of one pair, D components (by value: see pair_terms).
template <int D>
struct Separation {
  double c[D];
  double operator[](int d) const { return c[d]; }
  double& operator[](int d) { return c[d]; }
};

// The four symmetric scalars of one pair (see the top).
struct PairTerms {
  double fvr;   // F u_ij·r_ij
  double fp;    // F (p_i/ρ_i² + p_j/ρ_j² + Π_ij)
  double fpvr;  // F (p_i/ρ_i² + p_j/ρ_j² + Π_ij) u_ij·r_ij
  double mu;    // |μ_ij| of (12) for approaching pairs, 0 otherwise (the maximum enters (24))
};

// The pair {i, j} at distance r = sqrt(r2) > 0 with r_ij = dx. Kernel: a kernel object
// (kernels/radial_kernel.hpp) of the scheme's h. Viscous: Monaghan viscosity (11)–(12).
// dx is taken by value: the caller's loop is an OpenMP simd loop, whose lowering (before
// inlining) would turn an array whose address is passed into a per-lane "simd array" and stop
// the loop from vectorising.
template <bool Viscous, int D, class Kernel>
SPHARK_ALWAYS_INLINE PairTerms pair_terms(const ParticleFields<D>& pi, const ParticleFields<D>& pj, double r2,
                                          Separation<D> dx, const Kernel& kernel, const PairConstants& k) {
  const double r = std::sqrt(r2);
  // One division per pair: with viscosity w = 1/(r (r² + εh²) ρ̄) gives both 1/r and
  // z = 1/((r² + εh²) ρ̄) of (11)–(12).
  double inv_r, z = 0.0, den = 0.0, rhobar = 0.0;
  if constexpr (Viscous) {
    den = r2 + k.eps_h2;
    rhobar = 0.5 * (pi.rho + pj.rho);
    const double w = 1.0 / (r * den * rhobar);
    inv_r = w * den * rhobar;
    z = w * r;
  } else {
    inv_r = 1.0 / r;
  }
  const double F = kernel.gradient_factor(r * kernel.inv_h, inv_r);  // ∇_i W_ij = F r_ij
  double vr = 0.0;  // u_ij · r_ij (symmetric in i ↔ j)
  for (int d = 0; d < D; ++d) vr += (pi.v[d] - pj.v[d]) * dx[d];
  double Pij = pi.pr2 + pj.pr2;  // p_i/ρ_i² + p_j/ρ_j²
  double mu_abs = 0.0;
  if constexpr (Viscous) {
    // (12) μ_ij = h u_ij·r_ij / (r² + εh²) and (11) Π_ij = (−α c̄ μ + β μ²)/ρ̄, only for
    // approaching pairs (u_ij·r_ij < 0; else Π = 0).
    const double vr_in = vr < 0.0 ? vr : 0.0;
    const double mu = k.h * vr_in * z * rhobar;
    const double cbar = 0.5 * (pi.c + pj.c);
    Pij += mu * (k.beta * mu - k.alpha * cbar) * z * den;
    mu_abs = -mu;
  }
  const double fvr = F * vr, fp = F * Pij;
  return PairTerms{fvr, fp, fp * vr, mu_abs};
}

}  // namespace sphark::hydro
