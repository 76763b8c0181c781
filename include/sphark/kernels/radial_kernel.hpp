// What every SPH kernel of sphark shares: W(r, h) = σ_D / h^D · f(q), q = r/h, with compact
// support q < support (in units of h), and the factor F = (1/r) dW/dr of ∇_i W_ij = F r_ij.
//
// A kernel type K (kernels/*.hpp) defines, as static members:
//   name                      its case-file name (sph.kernel)
//   support                   the support radius in units of h (the cell size is support·h)
//   sigma()                   σ_D, so that ∫ W dV = 1
//   shape(q)                  f(q)
//   shape_gradient_over_q(q)  f'(q)/q, finite at q = 0, in the plain form (set-up, tests)
//   loop_gradient_over_q(q, h, inv_r)
//                             the same for the pair loop: branch-free (blends of the pieces,
//                             so the loop vectorises) and given 1/r, which the loop already
//                             has; where a piece needs 1/q it uses h · inv_r, multiplied last.
//                             The loop's pairs have q ≤ support (the compaction keeps
//                             r < support·h; its padding pairs sit at r = support·h, with zero
//                             mass), so it needs no clamp beyond the support: a clamp
//                             (max(·, 0)) became a branch in the loop and stopped the vectoriser
//                             (measured: Wendland C2 1.3x slower per pair; tests/build/vectorised.sh
//                             checks every compiled loop).
// and derives from RadialKernel<K, D> for the h-dependent norms below. The test suite checks
// for each kernel and dimension that ∫ W dV = 1, that both gradient forms equal a finite
// difference of W, and that W vanishes at the support.
#pragma once

// The pair loop's inner functions must be inlined for it to vectorise (and, in its AVX2
// build, to be compiled for AVX2 in place: see src/hydro/pair_traversal.hpp).
#if defined(__GNUC__) || defined(__clang__)
#define SPHARK_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define SPHARK_ALWAYS_INLINE inline
#endif

namespace sphark {

template <class K, int D>
struct RadialKernel {
  static_assert(D >= 1 && D <= 3, "dimension must be 1, 2 or 3");
  static constexpr int dimension = D;

  explicit RadialKernel(double h_) : h(h_), inv_h(1.0 / h_) {
    double hd = 1.0;
    for (int d = 0; d < D; ++d) hd *= h_;
    w_norm = K::sigma() / hd;
    g_norm = w_norm * inv_h * inv_h;
  }

  // W(r, h) for |r| = r.
  double value(double r) const { return w_norm * K::shape(r * inv_h); }
  // (1/r) dW/dr (finite at r = 0), so that ∇_i W_ij = gradient_factor(r_ij) · r_ij.
  double gradient_factor(double r) const { return g_norm * K::shape_gradient_over_q(r * inv_h); }
  // The same as the pair loop computes it, from q = r/h and 1/r (r > 0).
  SPHARK_ALWAYS_INLINE double gradient_factor(double q, double inv_r) const {
    return g_norm * K::loop_gradient_over_q(q, h, inv_r);
  }
  // The support radius support · h.
  double support_radius() const { return K::support * h; }

  double h;
  double inv_h;
  double w_norm;  // σ_D / h^D
  double g_norm;  // σ_D / h^(D+2)
};

}  // namespace sphark
