// The pair sums of the "modern" scheme (scene.hpp SchemeOptions; docs/cases.md "Schemes"): the
// paper's (7)–(12) extended by
//   * an adaptive smoothing length h_i = η (m_i/ρ_i)^{1/D} (η = particles.h_factor) with the
//     grad-h terms Ω_i = 1 + h_i/(D ρ_i) Σ_j m_j ∂W_ij(h_i)/∂h_i (self term included)
//     (Springel & Hernquist 2002; Price 2012, eqs. 103–115):
//       dρ_i/dt = (1/Ω_i) Σ_j m_j u_ij · ∇_i W_ij(h_i)                                    (7')
//       du_i/dt = −Σ_j m_j [p_i/(Ω_i ρ_i²) ∇_i W_ij(h_i) + p_j/(Ω_j ρ_j²) ∇_i W_ij(h_j)
//                           + Π_ij ∇_i W̄_ij]                                              (9')
//       dE_i/dt = p_i/(Ω_i ρ_i²) Σ_j m_j u_ij · ∇_i W_ij(h_i) + ½ Σ_j m_j Π_ij u_ij · ∇_i W̄_ij
//                 + Σ_j m_j α_u v_u (E_i − E_j)/ρ̄_ij r̂_ij · ∇_i W̄_ij                      (8')
//     with ∇W̄_ij = ½(∇W_ij(h_i) + ∇W_ij(h_j)). ρ is evolved by (7'), which is the time
//     derivative of the summation density Σ_j m_j W_ij(h_i) at h_i = η (m_i/ρ_i)^{1/D}: the
//     set-up starts ρ at that summation (setup.cpp "consistent start"), so the evolved ρ is the
//     summation density up to the integrator's error, with no iteration inside the Rhs and the
//     Rhs a function of the state alone (restart and any thread count: bitwise the same).
//   * Monaghan's viscosity (11)–(12) with h̄_ij = ½(h_i + h_j), α_ij = ½(α_i f_i + α_j f_j) and
//     β_ij = β α_ij / α (the ratio β/α of the case kept), α_i the switch's (else viscosity.alpha)
//     and f_i the Balsara factor (else 1);
//   * Price's (2008) artificial conductivity, coefficient α_u, signal speed
//     v_u = sqrt(|p_i − p_j| / ρ̄_ij) — the last line of (8');
//   * the Morris & Monaghan (1997) switch: dα_i/dt = −(α_i − α_min) σ c_i/h_i
//     + max(−∇·u_i, 0)(α_max − α_i), ∇·u_i = −(dρ_i/dt)/ρ_i, α_max = viscosity.alpha.
// With constant h, Ω_i = 1 and h_i = h. Every term of a pair is written symmetrically in i ↔ j
// (each particle sums its own pairs in a fixed order: the gather form, computed from both
// sides), so Σ m du/dt and Σ m (u·du/dt + dE/dt) vanish to round-off as in the paper's scheme.
//
// Two passes over the pairs (gather form, each particle's own sums: no write conflicts, the
// same order of every sum for any thread count): (1) Ω_i, ∇·u_i, |∇×u_i| (Balsara); (2) the
// forces. The cell size follows the largest support of this state (h_max), so the Rhs depends
// on the state only. Portable code, one compilation for every CPU: this is the accuracy path,
// not yet the fast one (docs/performance.md).
#pragma once

#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include "pair_loop.hpp"
#include "sphark/kernels/kernels.hpp"
#include "sphark/neighbours/cell_list.hpp"

namespace sphark::hydro::modern {
namespace {

using Clock = std::chrono::steady_clock;

// h_i = η (m/ρ)^{1/D}.
template <int D>
inline double smoothing_length(double eta, double m, double rho) {
  const double v = m / rho;
  if constexpr (D == 1) return eta * v;
  else if constexpr (D == 2) return eta * std::sqrt(v);
  else return eta * std::cbrt(v);
}

template <int D, class Kernel, bool Periodic>
class ModernTraversal final : public PairLoop {
 public:
  explicit ModernTraversal(const PhysicsParameters& p) : params_(p) {
    const auto& s = p.scheme;
    alpha_max_ = p.viscosity.enabled ? p.viscosity.alpha : 0.0;
    beta_over_alpha_ = p.viscosity.enabled && p.viscosity.alpha > 0.0 ? p.viscosity.beta / p.viscosity.alpha : 0.0;
    conductivity_ = s.conductivity;
  }

  void evaluate(const PairInput& in, PairOutput& out, int threads) override {
    if (in.n_halo != 0) throw std::logic_error("the modern scheme does not take boundary particles yet");
    const std::size_t n = in.n;
    const int nthreads = n < 4096 ? 1 : threads > 0 ? threads : omp_get_max_threads();
    const auto t0 = Clock::now();
    gather(in, nthreads);
    std::array<bool, 3> wraps = params_.wraps;
    cells_.configure(wraps, params_.domain_min, params_.domain_max, Kernel::support * h_max_);
    cells_.build(x_.data(), n, nthreads, /*store_coordinates=*/true);
    const auto t1 = Clock::now();
    first_pass(nthreads);
    second_pass(nthreads);
    const auto t2 = Clock::now();
    out.limits = scatter(in, out, nthreads);
    const auto t3 = Clock::now();
    timings.build_seconds += std::chrono::duration<double>(t1 - t0).count();
    timings.pair_seconds += std::chrono::duration<double>(t2 - t1).count();
    timings.scatter_seconds += std::chrono::duration<double>(t3 - t2).count();
  }

 private:
  // One particle's fields, in the state's order.
  struct Fields {
    double v[D];
    double m, rho, e, p, c, h, alpha;
    double pr2;      // p/(Ω ρ²) after the first pass (p/ρ² before)
    double f = 1.0;  // Balsara factor
  };
  struct Sums {
    double a[D];
    double de, drho, mu_max;
  };

  void gather(const PairInput& in, int nthreads) {
    const std::size_t n = in.n;
    f_.resize(n);
    x_.resize(n * D);
    s_.resize(n);
    omega_.resize(n);
    divv_.resize(n);
    const EquationOfState eos = params_.eos;
    const bool adaptive = params_.scheme.adaptive_h;
    const double eta = params_.eta, h0 = params_.h, alpha0 = alpha_max_;
    double h_max = 0.0;
#pragma omp parallel for num_threads(nthreads) reduction(max : h_max) schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      Fields& q = f_[i];
      for (int d = 0; d < D; ++d) {
        q.v[d] = in.velocity[i * D + d];
        x_[i * D + d] = in.position[i * D + d];
      }
      q.m = in.mass[i];
      q.rho = in.density[i];
      q.e = in.energy[i];
      q.p = eos.pressure(q.rho, q.e);  // (10)
      q.c = eos.sound_speed_of(q.rho, q.p);
      q.h = adaptive ? smoothing_length<D>(eta, q.m, q.rho) : h0;
      q.alpha = in.alpha ? in.alpha[i] : alpha0;
      q.pr2 = q.p / (q.rho * q.rho);
      q.f = 1.0;
      h_max = std::max(h_max, q.h);
    }
    if (!(h_max > 0.0) || !std::isfinite(h_max))
      throw std::invalid_argument("modern scheme: the largest smoothing length is " + std::to_string(h_max));
    h_max_ = h_max;
  }

  // Calls body(i, j, r2, dx) for every neighbour j ≠ i of particle i (cell order k) within
  // support × max(h_i, h_j), in a fixed order (the cell list's).
  template <class Body>
  void for_neighbours(std::size_t k, Body&& body) const {
    const auto& order = cells_.order();
    const std::size_t i = order[k];
    const double hi = f_[i].h;
    std::size_t c = cell_of(k);
    NeighbourSegment<D> seg[CellList<D>::max_segments];
    const int nseg = cells_.neighbour_segments(c, seg);
    double xi[D];
    for (int d = 0; d < D; ++d) xi[d] = cells_.coordinate(d)[k];
    for (int s = 0; s < nseg; ++s)
      for (std::uint32_t t = seg[s].begin; t < seg[s].end; ++t) {
        if (t == k) continue;
        const std::size_t j = order[t];
        double dx[D], r2 = 0.0;
        for (int d = 0; d < D; ++d) {
          dx[d] = xi[d] - (cells_.coordinate(d)[t] + (Periodic ? seg[s].shift[d] : 0.0));
          r2 += dx[d] * dx[d];
        }
        const double reach = Kernel::support * std::max(hi, f_[j].h);
        if (r2 < reach * reach) body(i, j, r2, dx);
      }
  }

  std::size_t cell_of(std::size_t k) const { return cell_index_[k]; }

  // ∂W/∂h = −(σ/h^{D+1}) (D f(q) + q f'(q)) and F = (1/r) dW/dr = (σ/h^{D+2}) f'(q)/q at q = r/h
  // (0 beyond the support).
  static double dw_dh(double r, double h) {
    const double q = r / h;
    if (!(q < Kernel::support)) return 0.0;
    return -Kernel::sigma() / power(h, D + 1) * (D * Kernel::shape(q) + q * q * Kernel::shape_gradient_over_q(q));
  }
  static double grad_factor(double r, double h) {
    const double q = r / h;
    if (!(q < Kernel::support)) return 0.0;
    return Kernel::sigma() / power(h, D + 2) * Kernel::shape_gradient_over_q(q);
  }
  static double power(double h, int k) {
    double v = 1.0;
    for (int a = 0; a < k; ++a) v *= h;
    return v;
  }

  // Pass 1: Ω_i (grad-h), ∇·u_i and, for Balsara, |∇×u_i|, per particle.
  void first_pass(int nthreads) {
    const std::size_t n = f_.size();
    cell_index_.resize(n);
    for (std::size_t c = 0; c < cells_.cell_count(); ++c)
      for (std::uint32_t k = cells_.cell_begin(c); k < cells_.cell_end(c); ++k) cell_index_[k] = c;
    const bool adaptive = params_.scheme.adaptive_h, balsara = params_.scheme.balsara && D > 1;
    const auto& order = cells_.order();
#pragma omp parallel for num_threads(nthreads) schedule(dynamic, 256)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k];
      const Fields& pi = f_[i];
      // Self term of Σ m_j ∂W_ij/∂h_i: q = 0, −D σ f(0) / h^{D+1}.
      double dwdh = adaptive ? pi.m * dw_dh(0.0, pi.h) : 0.0;
      double div = 0.0;  // Σ m_j F_i u_ij·r_ij
      double curl[3] = {0.0, 0.0, 0.0};
      for_neighbours(k, [&](std::size_t, std::size_t j, double r2, const double* dx) {
        const Fields& pj = f_[j];
        const double r = std::sqrt(r2);
        const double Fi = grad_factor(r, pi.h);
        double vij[D], vr = 0.0;
        for (int d = 0; d < D; ++d) {
          vij[d] = pi.v[d] - pj.v[d];
          vr += vij[d] * dx[d];
        }
        div += pj.m * Fi * vr;
        if (adaptive) dwdh += pj.m * dw_dh(r, pi.h);
        if constexpr (D == 2) {
          if (balsara) curl[2] += pj.m * Fi * (vij[0] * dx[1] - vij[1] * dx[0]);
        } else if constexpr (D == 3) {
          if (balsara) {
            curl[0] += pj.m * Fi * (vij[1] * dx[2] - vij[2] * dx[1]);
            curl[1] += pj.m * Fi * (vij[2] * dx[0] - vij[0] * dx[2]);
            curl[2] += pj.m * Fi * (vij[0] * dx[1] - vij[1] * dx[0]);
          }
        }
      });
      // Ω_i: floored at omega_floor. A lattice has Ω ≈ 1; an isolated particle (free
      // boundary, vacuum around) has Ω → 1 − ρ_sum/ρ ≈ 0, where (7')–(9') would divide by ~0;
      // the floor keeps the pair terms finite and changes no symmetry (conservation holds for
      // any positive Ω).
      const double omega = adaptive ? std::max(omega_floor, 1.0 + pi.h / (D * pi.rho) * dwdh) : 1.0;
      omega_[i] = omega;
      // dρ_i/dt (7') and ∇·u_i = −(dρ_i/dt)/ρ_i.
      s_[i].drho = div / omega;
      divv_[i] = -s_[i].drho / pi.rho;
      if (balsara) {
        const double curl_abs = std::sqrt(curl[0] * curl[0] + curl[1] * curl[1] + curl[2] * curl[2]) / (omega * pi.rho);
        const double dv = std::abs(divv_[i]);
        const double denom = dv + curl_abs + 1e-4 * pi.c / pi.h;
        f_[i].f = denom > 0.0 ? dv / denom : 1.0;
      }
    }
#pragma omp parallel for num_threads(nthreads) schedule(static)
    for (std::size_t i = 0; i < n; ++i) f_[i].pr2 = f_[i].p / (omega_[i] * f_[i].rho * f_[i].rho);
  }

  // Pass 2: the forces (9'), the energy (8') and max μ for (24).
  void second_pass(int nthreads) {
    const std::size_t n = f_.size();
    const auto& order = cells_.order();
    const bool viscous = params_.viscosity.enabled;
    const double eps = params_.viscosity.epsilon, bor = beta_over_alpha_, au = conductivity_;
#pragma omp parallel for num_threads(nthreads) schedule(dynamic, 256)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k];
      const Fields& pi = f_[i];
      double a[D] = {};
      double de = 0.0, mu_max = 0.0;
      for_neighbours(k, [&](std::size_t, std::size_t j, double r2, const double* dx) {
        const Fields& pj = f_[j];
        const double r = std::sqrt(r2);
        const double Fi = grad_factor(r, pi.h), Fj = grad_factor(r, pj.h);
        const double Fbar = 0.5 * (Fi + Fj);
        double vr = 0.0;
        for (int d = 0; d < D; ++d) vr += (pi.v[d] - pj.v[d]) * dx[d];
        const double rhobar = 0.5 * (pi.rho + pj.rho);
        double Pi = 0.0;  // Π_ij (11)
        if (viscous && vr < 0.0) {
          const double hbar = 0.5 * (pi.h + pj.h);
          const double mu = hbar * vr / (r2 + eps * hbar * hbar);  // (12)
          const double aij = 0.5 * (pi.alpha * pi.f + pj.alpha * pj.f);
          const double cbar = 0.5 * (pi.c + pj.c);
          Pi = (-aij * cbar * mu + bor * aij * mu * mu) / rhobar;
          mu_max = std::max(mu_max, -mu);
        }
        // (9'): symmetric in i ↔ j (pr2 = p/(Ω ρ²)).
        const double G = (pi.pr2 * Fi + pj.pr2 * Fj) + Pi * Fbar;
        for (int d = 0; d < D; ++d) a[d] -= pj.m * G * dx[d];
        // (8'): the pressure work with i's own kernel, half the viscous heating, conductivity.
        de += pj.m * (pi.pr2 * Fi * vr + 0.5 * Pi * Fbar * vr);
        if (au > 0.0) {
          const double vu = std::sqrt(std::abs(pi.p - pj.p) / rhobar);
          de += pj.m * au * vu * (pi.e - pj.e) / rhobar * Fbar * r;
        }
      });
      Sums& s = s_[i];
      for (int d = 0; d < D; ++d) s.a[d] = a[d];
      s.de = de;
      s.mu_max = mu_max;
    }
  }

  StepLimits scatter(const PairInput& in, PairOutput& out, int nthreads) {
    const std::size_t n = f_.size();
    const double beta_ratio = beta_over_alpha_;
    const bool sw = params_.scheme.viscosity_switch && out.dalpha;
    const double amin = params_.scheme.alpha_min, sigma = params_.scheme.decay, amax = alpha_max_;
    const std::uint8_t* mask = in.limit_mask;
    double min_force = std::numeric_limits<double>::infinity();
    double min_signal = std::numeric_limits<double>::infinity();
#pragma omp parallel for num_threads(nthreads) reduction(min : min_force, min_signal) schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      const Fields& q = f_[i];
      double a[D];
      for (int d = 0; d < D; ++d) a[d] = s_[i].a[d];
      if (params_.external.any()) params_.external.template add<D>(in.position + i * D, a);
      double a_sq = 0.0;
      for (int d = 0; d < D; ++d) {
        out.dposition[i * D + d] = q.v[d];
        out.dvelocity[i * D + d] = a[d];
        a_sq += a[d] * a[d];
      }
      out.ddensity[i] = s_[i].drho;
      out.denergy[i] = s_[i].de;
      if (sw) {
        const double source = std::max(-divv_[i], 0.0) * (amax - q.alpha);
        out.dalpha[i] = -(q.alpha - amin) * sigma * q.c / q.h + source;
      }
      const std::uint8_t criteria = mask ? mask[i] : std::uint8_t{limit_both};
      // (23) and (24) with the particle's own h and α (β scaled as in Π).
      if ((criteria & limit_force) && a_sq > 0.0) min_force = std::min(min_force, std::sqrt(q.h / std::sqrt(a_sq)));
      if (criteria & limit_signal) {
        const double al = params_.viscosity.enabled ? q.alpha : 0.0;
        min_signal = std::min(min_signal, q.h / (q.c + 1.2 * (al * q.c + beta_ratio * al * s_[i].mu_max)));
      }
    }
    return StepLimits{min_force, min_signal};
  }

  // Ω below this is taken as this (see first_pass).
  static constexpr double omega_floor = 0.1;

  PhysicsParameters params_;
  double alpha_max_ = 1.0, beta_over_alpha_ = 2.0, conductivity_ = 0.0, h_max_ = 0.0;
  CellList<D> cells_;
  std::vector<Fields> f_;
  std::vector<double> x_;
  std::vector<Sums> s_;
  std::vector<double> omega_, divv_;
  std::vector<std::size_t> cell_index_;
};

template <int D, class Kernel>
std::unique_ptr<PairLoop> make_for_dimension(const PhysicsParameters& p) {
  bool periodic = false;
  for (int d = 0; d < D; ++d) periodic = periodic || p.wraps[d];
  if (periodic) return std::make_unique<ModernTraversal<D, Kernel, true>>(p);
  return std::make_unique<ModernTraversal<D, Kernel, false>>(p);
}

}  // namespace

template <template <int> class Kernel>
std::unique_ptr<PairLoop> make(const PhysicsParameters& p) {
  switch (p.dimension) {
    case 1: return make_for_dimension<1, Kernel<1>>(p);
    case 2: return make_for_dimension<2, Kernel<2>>(p);
    case 3: return make_for_dimension<3, Kernel<3>>(p);
    default: throw std::invalid_argument("make_pair_loop: dimension must be 1, 2 or 3");
  }
}

}  // namespace sphark::hydro::modern
