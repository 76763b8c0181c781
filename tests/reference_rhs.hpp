// The test oracle of the Rhs: SPEC (7)–(12), the repulsion (25), the external forces and the
// step limits (23)–(24), evaluated over all O(n²) ordered pairs, as plainly as possible — no cell
// list, no symmetric pair loop, no compaction or padding, no blends: each particle's sums are
// written straight from the equations, pair by pair. It shares nothing with the production
// traversal (src/hydro/pair_traversal.hpp) or the pair terms (hydro/pair_terms.hpp); it uses the
// kernel's plain f(q) and f'(q)/q (checked against quadrature and finite differences in the
// `kernel` suite), the equation of state (eos.hpp) and the external forces (external_force.hpp).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "sphark/hydro/system.hpp"
#include "sphark/kernels/kernels.hpp"
#include "sphark/timestep.hpp"

namespace sphark::testing {

// One particle as the oracle sees it.
struct OracleParticle {
  std::array<double, 3> x{}, u{};
  double m = 0.0, rho = 0.0, e = 0.0;
  enum Role { gas, fixed, evolving } role = gas;  // fixed: Monaghan; evolving: Morris (ρ, E only)
  bool monaghan = false;                          // a source of the repulsion (25)
  bool moves = true;                              // its motion bounds the step: (23) applies
  bool bounds_signal = true;                      // its state bounds the step: (24) applies
};

struct OracleResult {
  std::vector<std::array<double, 3>> a;  // du/dt (9) + external + (25)
  std::vector<double> drho, de;          // (7), (8)
  StepLimits limits;
};

struct Repulsion {  // (25): F = D [(r0/r)^12 − (r0/r)^6] r_vec / r² for r < r0
  double D = 0.0, r0 = 0.0;
};

inline OracleResult reference_rhs(const PhysicsParameters& p, const std::vector<OracleParticle>& ps,
                                  Repulsion repulsion = {}) {
  const int D = p.dimension;
  const std::size_t n = ps.size();
  const double h = p.h;
  const double alpha = p.viscosity.enabled ? p.viscosity.alpha : 0.0;
  const double beta = p.viscosity.enabled ? p.viscosity.beta : 0.0;
  const double eps = p.viscosity.epsilon;
  const double support = kernel_info(p.kernel).support * h;
  // F(r) = (1/r) dW/dr = σ_D / h^(D+2) · f'(q)/q, q = r/h (the kernel's plain form).
  const auto F = [&](double r) {
    const double q = r / h;
    double s = 0.0;
    switch (D) {
      case 1: s = with_kernel<1>(p.kernel, [&](auto* k) { using K = std::remove_pointer_t<decltype(k)>; return K::sigma() * K::shape_gradient_over_q(q); }); break;
      case 2: s = with_kernel<2>(p.kernel, [&](auto* k) { using K = std::remove_pointer_t<decltype(k)>; return K::sigma() * K::shape_gradient_over_q(q); }); break;
      default: s = with_kernel<3>(p.kernel, [&](auto* k) { using K = std::remove_pointer_t<decltype(k)>; return K::sigma() * K::shape_gradient_over_q(q); }); break;
    }
    return s / std::pow(h, D + 2);
  };
  std::vector<double> pr(n), c(n);
  for (std::size_t i = 0; i < n; ++i) {
    pr[i] = p.eos.pressure(ps[i].rho, ps[i].e);          // (10)
    c[i] = p.eos.sound_speed_of(ps[i].rho, pr[i]);
  }
  OracleResult out;
  out.a.assign(n, {0.0, 0.0, 0.0});
  out.drho.assign(n, 0.0);
  out.de.assign(n, 0.0);
  std::vector<double> mu_max(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (ps[i].role == OracleParticle::fixed) continue;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      double rij[3] = {0, 0, 0}, uij[3] = {0, 0, 0}, r2 = 0.0, ur = 0.0;
      for (int d = 0; d < D; ++d) {
        rij[d] = ps[i].x[d] - ps[j].x[d];
        if (p.wraps[d]) {  // the nearest image across a periodic (or re-entry) seam, (26)
          const double L = p.domain_max[d] - p.domain_min[d];
          rij[d] -= L * std::round(rij[d] / L);
        }
        uij[d] = ps[i].u[d] - ps[j].u[d];
        r2 += rij[d] * rij[d];
        ur += uij[d] * rij[d];
      }
      const double r = std::sqrt(r2);
      if (!(r < support)) continue;
      // (11)–(12): Π_ij for approaching pairs only.
      double Pi = 0.0;
      if (p.viscosity.enabled && ur < 0.0) {
        const double mu = h * ur / (r2 + eps * h * h);
        const double cbar = 0.5 * (c[i] + c[j]), rhobar = 0.5 * (ps[i].rho + ps[j].rho);
        Pi = (-alpha * cbar * mu + beta * mu * mu) / rhobar;
        mu_max[i] = std::max(mu_max[i], std::abs(mu));
      }
      const double gradW = F(r);  // ∇_i W_ij = gradW · r_ij
      const double P = pr[i] / (ps[i].rho * ps[i].rho) + pr[j] / (ps[j].rho * ps[j].rho) + Pi;
      out.drho[i] += ps[j].m * ur * gradW;             // (7)
      out.de[i] += 0.5 * ps[j].m * P * ur * gradW;     // (8)
      for (int d = 0; d < D; ++d) out.a[i][d] -= ps[j].m * P * gradW * rij[d];  // (9)
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (ps[i].role != OracleParticle::gas) continue;
    double ext[3] = {0, 0, 0};
    if (D == 1) p.external.add<1>(ps[i].x.data(), ext);
    if (D == 2) p.external.add<2>(ps[i].x.data(), ext);
    if (D == 3) p.external.add<3>(ps[i].x.data(), ext);
    for (int d = 0; d < D; ++d) out.a[i][d] += ext[d];
    if (repulsion.r0 > 0.0)
      for (std::size_t j = 0; j < n; ++j) {
        if (!ps[j].monaghan) continue;
        double rv[3] = {0, 0, 0}, r2 = 0.0;
        for (int d = 0; d < D; ++d) {
          rv[d] = ps[i].x[d] - ps[j].x[d];
          if (p.wraps[d]) {
            const double L = p.domain_max[d] - p.domain_min[d];
            rv[d] -= L * std::round(rv[d] / L);
          }
          r2 += rv[d] * rv[d];
        }
        const double r = std::sqrt(r2);
        if (!(r < repulsion.r0) || r == 0.0) continue;
        const double s = repulsion.r0 / r;
        const double f = repulsion.D * (std::pow(s, 12) - std::pow(s, 6)) / r2;  // (25)
        for (int d = 0; d < D; ++d) out.a[i][d] += f * rv[d];
      }
  }
  // (23) and (24), before the Courant number of (22).
  for (std::size_t i = 0; i < n; ++i) {
    double a2 = 0.0;
    for (int d = 0; d < D; ++d) a2 += out.a[i][d] * out.a[i][d];
    if (ps[i].moves && a2 > 0.0) out.limits.force_dt = std::min(out.limits.force_dt, std::sqrt(h / std::sqrt(a2)));
    if (ps[i].bounds_signal)
      out.limits.signal_dt = std::min(out.limits.signal_dt, h / (c[i] + 1.2 * (alpha * c[i] + beta * mu_max[i])));
  }
  return out;
}

}  // namespace sphark::testing
