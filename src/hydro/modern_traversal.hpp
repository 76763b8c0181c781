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
#include <cstdint>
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
    h_max_ = largest_h(in, nthreads);
    cells_.configure(params_.wraps, params_.domain_min, params_.domain_max, Kernel::support * h_max_);
    cells_.build(in.position, n, nthreads, /*store_coordinates=*/true);
    gather(in, nthreads);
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
  // One particle's fields (per-particle arrays are in cell order: gather()).
  struct Fields {
    double v[D];
    double m, rho, e, p, c, h, alpha;
    double inv_h, gnorm, dnorm;  // 1/h, σ/h^{D+2}, σ/h^{D+1}
    double pr2;      // p/(Ω ρ²) after the first pass (p/ρ² before)
    double f = 1.0;  // Balsara factor
  };
  struct Sums {
    double a[D];
    double de, drho, mu_max;
  };
  // One neighbour of a particle (collect()).
  struct Pair {
    double dx[D];  // r_ij
    double r, Fi, Fj;
    std::uint32_t j;
  };

  // The largest h of the state (the cell size is the support of it).
  double largest_h(const PairInput& in, int nthreads) const {
    const std::size_t n = in.n;
    double h_max = 0.0;
    if (!params_.scheme.adaptive_h) {
      h_max = params_.h;
    } else {
      const double eta = params_.eta;
#pragma omp parallel for num_threads(nthreads) reduction(max : h_max) schedule(static)
      for (std::size_t i = 0; i < n; ++i) h_max = std::max(h_max, smoothing_length<D>(eta, in.mass[i], in.density[i]));
    }
    if (!(h_max > 0.0) || !std::isfinite(h_max))
      throw std::invalid_argument("modern scheme: the largest smoothing length is " + std::to_string(h_max));
    return h_max;
  }

  // Every per-particle array below is in cell order (index k; order()[k] is the state's index):
  // the neighbours of a cell are then contiguous in memory.
  void gather(const PairInput& in, int nthreads) {
    const std::size_t n = in.n;
    f_.resize(n);
    s_.resize(n);
    omega_.resize(n);
    divv_.resize(n);
    const EquationOfState eos = params_.eos;
    const bool adaptive = params_.scheme.adaptive_h;
    const double eta = params_.eta, h0 = params_.h, alpha0 = alpha_max_;
    const auto& order = cells_.order();
#pragma omp parallel for num_threads(nthreads) schedule(static)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k];
      Fields& q = f_[k];
      for (int d = 0; d < D; ++d) q.v[d] = in.velocity[i * D + d];
      q.m = in.mass[i];
      q.rho = in.density[i];
      q.e = in.energy[i];
      q.p = eos.pressure(q.rho, q.e);  // (10)
      q.c = eos.sound_speed_of(q.rho, q.p);
      q.h = adaptive ? smoothing_length<D>(eta, q.m, q.rho) : h0;
      q.alpha = in.alpha ? in.alpha[i] : alpha0;
      q.inv_h = 1.0 / q.h;
      q.dnorm = Kernel::sigma() / power(q.h, D + 1);
      q.gnorm = q.dnorm * q.inv_h;
      q.pr2 = q.p / (q.rho * q.rho);
      q.f = 1.0;
    }
  }

  // The neighbours j ≠ i of particle i (cell order k) within support × max(h_i, h_j), in the
  // cell list's order, appended to `list` with r_ij, the kernel factors F(r, h_i), F(r, h_j) and
  // i's ∂W/∂h: pass 1 builds them, pass 2 reads them (one candidate scan per evaluation).
  void collect(std::size_t k, std::vector<Pair>& list) const {
    const double hi = f_[k].h;
    NeighbourSegment<D> seg[CellList<D>::max_segments];
    const int nseg = cells_.neighbour_segments(cell_index_[k], seg);
    double xi[D];
    for (int d = 0; d < D; ++d) xi[d] = cells_.coordinate(d)[k];
    for (int s = 0; s < nseg; ++s)
      for (std::uint32_t t = seg[s].begin; t < seg[s].end; ++t) {
        if (t == k) continue;
        const std::size_t j = t;
        Pair q;
        double r2 = 0.0;
        for (int d = 0; d < D; ++d) {
          q.dx[d] = xi[d] - (cells_.coordinate(d)[t] + (Periodic ? seg[s].shift[d] : 0.0));
          r2 += q.dx[d] * q.dx[d];
        }
        const double hj = f_[j].h;
        const double reach = Kernel::support * std::max(hi, hj);
        if (!(r2 < reach * reach)) continue;
        q.j = static_cast<std::uint32_t>(j);
        q.r = std::sqrt(r2);
        q.Fi = grad_factor(q.r, f_[k]);
        q.Fj = grad_factor(q.r, f_[j]);
        list.push_back(q);
      }
  }

  // ∂W/∂h = −(σ/h^{D+1}) (D f(q) + q f'(q)) and F = (1/r) dW/dr = (σ/h^{D+2}) f'(q)/q at q = r/h
  // of particle p (0 beyond the support).
  static double dw_dh(double r, const Fields& p) {
    const double q = r * p.inv_h;
    if (!(q < Kernel::support)) return 0.0;
    return -p.dnorm * (D * Kernel::shape(q) + q * q * Kernel::shape_gradient_over_q(q));
  }
  static double grad_factor(double r, const Fields& p) {
    const double q = r * p.inv_h;
    if (!(q < Kernel::support)) return 0.0;
    return p.gnorm * Kernel::shape_gradient_over_q(q);
  }
  static double power(double h, int k) {
    double v = 1.0;
    for (int a = 0; a < k; ++a) v *= h;
    return v;
  }

  // Pass 1: the neighbour lists, Ω_i (grad-h), ∇·u_i and, for Balsara, |∇×u_i|, per particle.
  // Static chunks of the cell order, one per thread: thread t's lists in lists_[t], particle k's
  // in its thread's (the order of each sum is that of the
  // list, whatever the thread count). Particle k's list is [list_begin_[k], list_end_[k]).
  void first_pass(int nthreads) {
    const std::size_t n = f_.size();
    cell_index_.resize(n);
    for (std::size_t c = 0; c < cells_.cell_count(); ++c)
      for (std::uint32_t k = cells_.cell_begin(c); k < cells_.cell_end(c); ++k) cell_index_[k] = c;
    const bool adaptive = params_.scheme.adaptive_h, balsara = params_.scheme.balsara && D > 1;
    if (lists_.size() < static_cast<std::size_t>(nthreads)) lists_.resize(nthreads);
    list_begin_.resize(n);
    list_end_.resize(n);
    chunk_.assign(nthreads + 1, n);
    for (int t = 0; t <= nthreads; ++t) chunk_[t] = n * std::size_t(t) / std::size_t(nthreads);
#pragma omp parallel num_threads(nthreads)
    {
      const int t = omp_get_thread_num();
      std::vector<Pair>& list = lists_[t];
      list.clear();
      for (std::size_t k = chunk_[t]; k < chunk_[t + 1]; ++k) {
        const std::size_t i = k;
        const Fields& pi = f_[i];
        list_begin_[k] = list.size();
        collect(k, list);
        list_end_[k] = list.size();
        // Self term of Σ m_j ∂W_ij/∂h_i: q = 0, −D σ f(0) / h^{D+1}.
        double dwdh = adaptive ? pi.m * dw_dh(0.0, pi) : 0.0;
        double div = 0.0;  // Σ m_j F_i u_ij·r_ij
        double curl[3] = {0.0, 0.0, 0.0};
        for (std::size_t q = list_begin_[k]; q < list_end_[k]; ++q) {
          const Pair& pr = list[q];
          const Fields& pj = f_[pr.j];
          const double Fi = pr.Fi;
          double vij[D], vr = 0.0;
          for (int d = 0; d < D; ++d) {
            vij[d] = pi.v[d] - pj.v[d];
            vr += vij[d] * pr.dx[d];
          }
          div += pj.m * Fi * vr;
          if (adaptive) dwdh += pj.m * dw_dh(pr.r, pi);
          if constexpr (D == 2) {
            if (balsara) curl[2] += pj.m * Fi * (vij[0] * pr.dx[1] - vij[1] * pr.dx[0]);
          } else if constexpr (D == 3) {
            if (balsara) {
              curl[0] += pj.m * Fi * (vij[1] * pr.dx[2] - vij[2] * pr.dx[1]);
              curl[1] += pj.m * Fi * (vij[2] * pr.dx[0] - vij[0] * pr.dx[2]);
              curl[2] += pj.m * Fi * (vij[0] * pr.dx[1] - vij[1] * pr.dx[0]);
            }
          }
        }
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
    }
#pragma omp parallel for num_threads(nthreads) schedule(static)
    for (std::size_t i = 0; i < n; ++i) f_[i].pr2 = f_[i].p / (omega_[i] * f_[i].rho * f_[i].rho);
  }

  // Pass 2: the forces (9'), the energy (8') and max μ for (24), over pass 1's lists (the same
  // chunks: nthreads is the same within an evaluation).
  void second_pass(int nthreads) {
    const bool viscous = params_.viscosity.enabled;
    const double eps = params_.viscosity.epsilon, bor = beta_over_alpha_, au = conductivity_;
#pragma omp parallel num_threads(nthreads)
    {
      const int t = omp_get_thread_num();
      const std::vector<Pair>& list = lists_[t];
      for (std::size_t k = chunk_[t]; k < chunk_[t + 1]; ++k) {
        const std::size_t i = k;
        const Fields& pi = f_[i];
        double a[D] = {};
        double de = 0.0, mu_max = 0.0;
        for (std::size_t q = list_begin_[k]; q < list_end_[k]; ++q) {
          const Pair& pr = list[q];
          const Fields& pj = f_[pr.j];
          const double r = pr.r, Fi = pr.Fi, Fj = pr.Fj;
          const double Fbar = 0.5 * (Fi + Fj);
          double vr = 0.0;
          for (int d = 0; d < D; ++d) vr += (pi.v[d] - pj.v[d]) * pr.dx[d];
          const double rhobar = 0.5 * (pi.rho + pj.rho);
          double Pi = 0.0;  // Π_ij (11)
          if (viscous && vr < 0.0) {
            const double hbar = 0.5 * (pi.h + pj.h);
            const double mu = hbar * vr / (r * r + eps * hbar * hbar);  // (12)
            const double aij = 0.5 * (pi.alpha * pi.f + pj.alpha * pj.f);
            const double cbar = 0.5 * (pi.c + pj.c);
            Pi = (-aij * cbar * mu + bor * aij * mu * mu) / rhobar;
            mu_max = std::max(mu_max, -mu);
          }
          // (9'): symmetric in i ↔ j (pr2 = p/(Ω ρ²)).
          const double G = (pi.pr2 * Fi + pj.pr2 * Fj) + Pi * Fbar;
          for (int d = 0; d < D; ++d) a[d] -= pj.m * G * pr.dx[d];
          // (8'): the pressure work with i's own kernel, half the viscous heating, conductivity.
          de += pj.m * (pi.pr2 * Fi * vr + 0.5 * Pi * Fbar * vr);
          if (au > 0.0) {
            const double vu = std::sqrt(std::abs(pi.p - pj.p) / rhobar);
            de += pj.m * au * vu * (pi.e - pj.e) / rhobar * Fbar * r;
          }
        }
        Sums& sm = s_[i];
        for (int d = 0; d < D; ++d) sm.a[d] = a[d];
        sm.de = de;
        sm.mu_max = mu_max;
      }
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
    const auto& order = cells_.order();
#pragma omp parallel for num_threads(nthreads) reduction(min : min_force, min_signal) schedule(static)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k];  // back to the state's order
      const Fields& q = f_[k];
      double a[D];
      for (int d = 0; d < D; ++d) a[d] = s_[k].a[d];
      if (params_.external.any()) params_.external.template add<D>(in.position + i * D, a);
      double a_sq = 0.0;
      for (int d = 0; d < D; ++d) {
        out.dposition[i * D + d] = q.v[d];
        out.dvelocity[i * D + d] = a[d];
        a_sq += a[d] * a[d];
      }
      out.ddensity[i] = s_[k].drho;
      out.denergy[i] = s_[k].de;
      if (sw) {
        const double source = std::max(-divv_[k], 0.0) * (amax - q.alpha);
        out.dalpha[i] = -(q.alpha - amin) * sigma * q.c / q.h + source;
      }
      const std::uint8_t criteria = mask ? mask[i] : std::uint8_t{limit_both};
      // (23) and (24) with the particle's own h and α (β scaled as in Π).
      if ((criteria & limit_force) && a_sq > 0.0) min_force = std::min(min_force, std::sqrt(q.h / std::sqrt(a_sq)));
      if (criteria & limit_signal) {
        const double al = params_.viscosity.enabled ? q.alpha : 0.0;
        min_signal = std::min(min_signal, q.h / (q.c + 1.2 * (al * q.c + beta_ratio * al * s_[k].mu_max)));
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
  std::vector<Sums> s_;
  std::vector<double> omega_, divv_;
  std::vector<std::size_t> cell_index_;
  std::vector<std::vector<Pair>> lists_;               // per thread (first_pass)
  std::vector<std::size_t> list_begin_, list_end_, chunk_;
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
