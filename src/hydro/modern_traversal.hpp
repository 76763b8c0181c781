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
//     v_u = sqrt(|p_i − p_j| / ρ̄_ij) — the last line of (8') — or, gated, v_u = 0 for a pair
//     whose p and E differ in opposite signs, (p_i − p_j)(E_i − E_j) ≤ 0 (scene.hpp): at a
//     contact whose E is as wide as its ρ, smoothing E further would raise |p_i − p_j|, and
//     Price's signal speed, ∝ √ of the residual blip, would keep widening it for as long as
//     the run lasts (Toro 5: width ∝ h^0.6, docs/validation.md); and, either way, v_u = 0 for a
//     pair whose pressures differ by at most θ of their mean, |p_i − p_j| ≤ θ (p_i + p_j)/2
//     (θ = sph.conductivity_threshold; 0: no threshold), which stops a contact's widening once
//     its residual differences are that small;
//   * the Morris & Monaghan (1997) switch: dα_i/dt = −(α_i − α_min) σ c_i/h_i
//     + max(−∇·u_i, 0)(α_max − α_i), ∇·u_i = −(dρ_i/dt)/ρ_i, α_max = viscosity.alpha.
// With constant h, Ω_i = 1 and h_i = h. Every term of a pair is written symmetrically in i ↔ j,
// so Σ m du/dt and Σ m (u·du/dt + dE/dt) vanish to round-off as in the paper's scheme.
//
// Symmetric traversal, as the paper's (pair_traversal.hpp, whose compaction and two-colour slab
// schedule it shares: pair_isa.hpp): each unordered pair within support × max(h_i, h_j) is
// evaluated once, its terms added to both particles, every particle's sums in one fixed order
// for any thread count. Two passes over the pairs, each a full traversal (pass 2 needs every
// Ω_j and f_j): (1) Σ m_j ∂W_ij/∂h_i (Ω_i), ∇·u_i and ∇×u_i (Balsara); (2) the forces and the
// energy. Each pass compacts a particle's half-stencil candidates into a neighbour list (SoA),
// then one vectorisable loop over the list computes each pair's kernel factors F(r, h_i) and
// F(r, h_j) once, i's sums and j's terms, and a scalar loop adds j's terms to j. The cell size
// is the support of the state's largest h (h_max) — or, when a few particles have an h far above
// the others' (a gas's edge in vacuum), of a smaller h_cell fixed by the histogram of h
// (largest_h), those few finding their pairs in a pass of their own (outlier_pairs) — so the Rhs
// depends on the state only; a particle's candidates in a neighbour cell are compacted within
// support × max(h_i, the cell's largest h), a superset of its pairs (the others have F = 0 on
// both sides: exact zeros, and they are kept out of max μ). Compiled per kernel and instruction
// set (modern_loop_*.cpp), as the paper's loop.
#pragma once
#ifndef SPHARK_KERNEL_ISA
#error "define SPHARK_KERNEL_ISA before including modern_traversal.hpp"
#endif
// Before the target region: shared inline code stays baseline.
#include <limits>
#include <memory>
#include <string>

#include "pair_isa.hpp"

// The vector loops' width: 4 doubles (one 256-bit vector; the AVX-512 build prefers 256-bit
// vectors, pair_isa.hpp), but 8 in 3D with AVX-512, where ~37 pairs per particle fill them
// (measured, bench rhs 1e5: 3D 13% faster, 2D, with ~10 pairs padded to 16, 13% slower).
#if defined(SPHARK_KERNEL_AVX512)
#define SPHARK_MODERN_SIMDLEN simdlen(lanes)
#define SPHARK_MODERN_LANES (D == 3 ? 8 : 4)
#else
#define SPHARK_MODERN_SIMDLEN
#define SPHARK_MODERN_LANES 4
#endif

namespace sphark::hydro::SPHARK_KERNEL_ISA {
namespace {

// h_i = η (m/ρ)^{1/D}.
template <int D>
inline double smoothing_length(double eta, double m, double rho) {
  const double v = m / rho;
  if constexpr (D == 1) return eta * v;
  else if constexpr (D == 2) return eta * std::sqrt(v);
  else return eta * std::cbrt(v);
}

template <int D, class Kernel, bool Periodic>
class ModernTraversal final : public PairLoop, private SlabPlan {
 public:
  explicit ModernTraversal(const PhysicsParameters& p) : params_(p) {
    const auto& s = p.scheme;
    alpha_max_ = p.viscosity.enabled ? p.viscosity.alpha : 0.0;
    beta_over_alpha_ = p.viscosity.enabled && p.viscosity.alpha > 0.0 ? p.viscosity.beta / p.viscosity.alpha : 0.0;
    conductivity_ = s.conductivity;
    gated_ = s.conductivity_signal == SchemeOptions::ConductivitySignal::gated;
    half_threshold_ = 0.5 * s.conductivity_threshold;
  }

  void evaluate(const PairInput& in, PairOutput& out, int threads) override {
    if (in.n_halo != 0) throw std::logic_error("the modern scheme does not take boundary particles yet");
    const std::size_t n = in.n;
    const int nthreads = n < 4096 ? 1 : threads > 0 ? threads : omp_get_max_threads();
    const auto t0 = Clock::now();
    h_max_ = largest_h(in, nthreads);
    cells_.configure(params_.wraps, params_.domain_min, params_.domain_max, Kernel::support * h_cell_);
    cells_.build(in.position, n, nthreads, /*store_coordinates=*/false);
    plan(cells_, nthreads);
    gather(in, nthreads);
    set_aside_outliers();
    const auto t1 = Clock::now();
    traverse<1>(nthreads);
    outlier_pairs<1>();
    between_passes(nthreads);
    traverse<2>(nthreads);
    outlier_pairs<2>();
    const auto t2 = Clock::now();
    out.limits = scatter(in, out, nthreads);
    const auto t3 = Clock::now();
    timings.build_seconds += std::chrono::duration<double>(t1 - t0).count();
    timings.pair_seconds += std::chrono::duration<double>(t2 - t1).count();
    timings.scatter_seconds += std::chrono::duration<double>(t3 - t2).count();
  }

 private:
  // One particle's fields, in cell order (gather()); record n is the padding neighbour (m = 0,
  // h = h_max: every pair term with it is exactly 0). Pass 1 reads Near, one cache line: with
  // pass 2's Fields (two) the loads of the neighbours' records took 40% of pass 1 (perf).
  struct alignas(64) Near {
    double v[D];
    double m, h, inv_h;
    double gnorm, dnorm;  // σ/h^{D+2}, σ/h^{D+1}
  };
  struct alignas(64) Fields {
    double v[D];
    double m, h, inv_h, gnorm;
    double rho, p, c, e;
    double pr2;  // p/(Ω ρ²) after pass 1
    double af;   // α f (f: the Balsara factor after pass 1); 0 without viscosity
  };
  // Pass 1's sums: Σ m_j ∂W_ij/∂h_i, Σ m_j F_i u_ij·r_ij, Σ m_j F_i (u_ij × r_ij).
  // 3D: j's share of dwdh, div, curl x, y in one 4-lane fused multiply-add (fma4, pair_isa.hpp).
  static constexpr int curl_components = D == 3 ? 3 : 1;
  struct Sums1 {
    double dwdh, div;
    double curl[curl_components];
  };
  // Pass 2's sums: du/dt (9'), dE/dt (8'), max μ; 3D: j's a_x, a_y, a_z, dE/dt in one fma4.
  struct Sums2 {
    double a[D];
    double de, mu_max;
  };

  // The largest h of the state, h_max_, and the h of the cell size, h_cell_ (the cells are
  // support × h_cell_ wide). h_cell_ = h_max_, unless a few particles have an h far above the
  // rest's — the edge of a gas expanding into vacuum: at a free end of Toro's Test 5 h_max was
  // 200 times the median h, the cells as wide, and every particle's candidates as many (most
  // of a 1D run's time). Then those few, the outliers (h > h_cell_), find their pairs apart
  // (outlier_pairs) and h_cell_ is h_max / 2^b for the largest b with at most n/16 outliers
  // and h_cell_ at least 4 × the median h's power-of-two bin (h_max/2^b_med). A histogram of
  // b_i = ⌊log2(h_max/h_i)⌋ (integer counts: the same for any thread count) gives both. On a
  // periodic grid, or without adaptive h, h_cell_ = h_max_.
  double largest_h(const PairInput& in, int nthreads) {
    const std::size_t n = in.n;
    double h_max = 0.0, h_min = std::numeric_limits<double>::infinity();
    if (!params_.scheme.adaptive_h) {
      h_max = h_min = params_.h;
    } else {
      const double eta = params_.eta;
#pragma omp parallel for num_threads(nthreads) reduction(max : h_max) reduction(min : h_min) schedule(static)
      for (std::size_t i = 0; i < n; ++i) {
        const double h = smoothing_length<D>(eta, in.mass[i], in.density[i]);
        h_max = std::max(h_max, h);
        h_min = std::min(h_min, h);
      }
    }
    if (!(h_max > 0.0) || !std::isfinite(h_max))
      throw std::invalid_argument("modern scheme: the largest smoothing length is " + std::to_string(h_max));
    h_cell_ = h_max;
    // b_med ≤ ⌊log2(h_max/h_min)⌋ ≤ 2 below: no b > 0 qualifies, and the histogram is not made.
    if (Periodic || !params_.scheme.adaptive_h || n < 64 || h_max < 8.0 * h_min) return h_max;
    constexpr int bins = 32;
    std::size_t count[bins] = {};
    const double eta = params_.eta;
#pragma omp parallel for num_threads(nthreads) reduction(+ : count[:bins]) schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      const double ratio = h_max / smoothing_length<D>(eta, in.mass[i], in.density[i]);  // ≥ 1
      int e = 0;
      std::frexp(ratio, &e);  // ratio ∈ [2^(e−1), 2^e): ⌊log2 ratio⌋ = e − 1
      ++count[std::clamp(e - 1, 0, bins - 1)];
    }
    int b_med = 0;
    for (std::size_t below = 0; b_med < bins; ++b_med) {  // bin of the median (from the largest h)
      below += count[b_med];
      if (2 * below >= n) break;
    }
    std::size_t above = 0;  // particles with h > h_max / 2^b
    int b = 0;
    for (int c = 1; c <= b_med - 2; ++c) {
      above += count[c - 1];
      if (16 * above > n) break;
      b = c;
    }
    h_cell_ = std::ldexp(h_max, -b);
    return h_max;
  }

  // The outliers (h > h_cell_, see largest_h), in cell order: their coordinates kept in
  // outlier_x_ and replaced in x_ by NaN, so that the cell traversal's compaction (r² < reach²,
  // false for NaN) never pairs them; outlier_pairs() then adds all their pairs.
  void set_aside_outliers() {
    outliers_.clear();
    for (auto& x : outlier_x_) x.clear();
    if (!(h_max_ > h_cell_)) return;
    const std::size_t n = h_.size();
    for (std::size_t k = 0; k < n; ++k)
      if (h_[k] > h_cell_) {
        outliers_.push_back(static_cast<std::uint32_t>(k));
        for (int d = 0; d < D; ++d) {
          outlier_x_[d].push_back(x_[d][k]);
          x_[d][k] = std::numeric_limits<double>::quiet_NaN();
        }
      }
    for (auto& x : outlier_x_) x.resize(x.size() + 8, 0.0);  // readable past the last (compact())
  }

  // Pass Pass over the pairs of the outliers, after the cell traversal's, on one thread and in
  // cell order (so the same for any thread count): each outlier's list is every particle within
  // support × h_k in the cells its support overlaps (the others' h is below h_cell_, so the
  // pair's reach is support × h_k) and the outliers after it within support × max(h_k, h_j),
  // then the pass's own pair function, as for any particle's list.
  template <int Pass>
  void outlier_pairs() {
    if (outliers_.empty()) return;
    if (lists_.empty()) lists_.resize(1);
    NeighbourList& nb = lists_[0];
    const double* X[D];
    for (int d = 0; d < D; ++d) X[d] = x_[d].data();
    const std::size_t no = outliers_.size();
    for (std::size_t o = 0; o < no; ++o) {
      const std::uint32_t k = outliers_[o];
      const double reach = Kernel::support * h_[k];
      double xs[D];
      std::array<double, D> lo, hi;
      for (int d = 0; d < D; ++d) {
        xs[d] = outlier_x_[d][o];
        lo[d] = xs[d] - reach;
        hi[d] = xs[d] + reach;
      }
      std::size_t candidates = no;
      cells_.for_each_range_in_box(lo, hi, [&](std::uint32_t b, std::uint32_t e) { candidates += e - b; });
      nb.reserve(candidates + lanes + 8);
      double* ND[D];
      for (int d = 0; d < D; ++d) ND[d] = nb.dx[d].data();
      std::size_t m = 0;
      cells_.for_each_range_in_box(lo, hi, [&](std::uint32_t b, std::uint32_t e) {
        m = compact<D>(xs, X, b, e, reach * reach, m, nb.j.data(), nb.r2.data(), ND);
      });
      const double* OX[D];
      for (int d = 0; d < D; ++d) OX[d] = outlier_x_[d].data();
      for (std::size_t o2 = o + 1; o2 < no; ++o2) {
        const double r = Kernel::support * std::max(h_[k], h_[outliers_[o2]]);
        const std::size_t before = m;
        m = compact<D>(xs, OX, o2, o2 + 1, r * r, m, nb.j.data(), nb.r2.data(), ND);
        if (m > before) nb.j[before] = outliers_[o2];
      }
      pad(nb, m);
      std::size_t* const NJ = nb.j.data();
      const double* const NR2 = nb.r2.data();
      const std::size_t m_padded = (m + lanes - 1) / lanes * lanes;
      if constexpr (Pass == 1) pair1(k, NJ, NR2, ND, nb, m, m_padded);
      else pair2(k, NJ, NR2, ND, nb, m, m_padded);
    }
  }

  // Per-particle fields, coordinates (padded for the compaction) and cleared sums, in cell
  // order (index k; order()[k] is the state's index).
  void gather(const PairInput& in, int nthreads) {
    const std::size_t n = in.n;
    if (f_.size() != n + 1) f_.resize(n + 1);
    if (near_.size() != n + 1) near_.resize(n + 1);
    for (auto& x : x_)
      if (x.size() != n + 8) x.assign(n + 8, 0.0);  // readable past the last (compact())
    s1_.resize(n);
    s2_.resize(n);
    h_.resize(n);
    drho_.resize(n);
    divv_.resize(n);
    {
      Fields& pad = f_[n];
      pad = Fields{};
      pad.h = h_max_;
      pad.inv_h = 1.0 / h_max_;
      pad.rho = 1.0;
      near_[n] = Near{};
      near_[n].h = pad.h;
      near_[n].inv_h = pad.inv_h;
    }
    const EquationOfState eos = params_.eos;
    const bool adaptive = params_.scheme.adaptive_h;
    const double eta = params_.eta, h0 = params_.h, alpha0 = alpha_max_;
    const bool viscous = params_.viscosity.enabled;
    const auto& order = cells_.order();
#pragma omp parallel num_threads(nthreads)
    for (std::size_t part = omp_get_thread_num(); part + 1 < part_k_.size(); part += omp_get_num_threads())
      for (std::size_t k = part_k_[part]; k < part_k_[part + 1]; ++k) {
        const std::size_t i = order[k];
        Fields& q = f_[k];
        for (int d = 0; d < D; ++d) {
          x_[d][k] = Periodic ? cells_.wrap(d, in.position[i * D + d]) : in.position[i * D + d];
          q.v[d] = in.velocity[i * D + d];
        }
        q.m = in.mass[i];
        q.rho = in.density[i];
        q.e = in.energy[i];
        q.p = eos.pressure(q.rho, q.e);  // (10)
        q.c = eos.sound_speed_of(q.rho, q.p);
        q.h = h_[k] = adaptive ? smoothing_length<D>(eta, q.m, q.rho) : h0;
        q.inv_h = 1.0 / q.h;
        const double dnorm = Kernel::sigma() / power(q.h, D + 1);
        q.gnorm = dnorm * q.inv_h;
        Near& r = near_[k];
        for (int d = 0; d < D; ++d) r.v[d] = q.v[d];
        r.m = q.m;
        r.h = q.h;
        r.inv_h = q.inv_h;
        r.gnorm = q.gnorm;
        r.dnorm = dnorm;
        q.pr2 = 0.0;
        q.af = viscous ? (in.alpha ? in.alpha[i] : alpha0) : 0.0;  // × f after pass 1
        s1_[k] = Sums1{};
        s2_[k] = Sums2{};
      }
  }

  static double power(double h, int k) {
    double v = 1.0;
    for (int a = 0; a < k; ++a) v *= h;
    return v;
  }

  // q = r/h clamped to the support: the kernels' loop forms are for q ≤ support and vanish
  // there (a pair beyond one side's support has F = 0 and ∂W/∂h = 0 on that side).
  SPHARK_ALWAYS_INLINE static double clamp_q(double r, double inv_h) {
    const double q = r * inv_h;
    return q < Kernel::support ? q : Kernel::support;
  }

  // The neighbour list (pair_isa.hpp) with j's pair terms (pass A → pass B).
  using NeighbourList = PairList<D, 2 + curl_components>;

  // One pass over every pair (see the top): the slab schedule, each cell's half stencil, each
  // particle's neighbour list, then pair<Pass>().
  template <int Pass>
  void traverse(int nthreads) {
    if (lists_.size() < static_cast<std::size_t>(nthreads)) lists_.resize(nthreads);
    const double* X[D];
    for (int d = 0; d < D; ++d) X[d] = x_[d].data();
#pragma omp parallel num_threads(nthreads)
    {
      NeighbourList& nb = lists_[omp_get_thread_num()];
      each_slab([&](std::size_t slab) {
        const std::size_t per_layer = cells_.cells_per_layer();
        const std::size_t first = slab * width_ * per_layer;
        const std::size_t last = std::min(cells_.layer_count(), (slab + 1) * width_) * per_layer;
        for (std::size_t c = first; c < last; ++c)
          if (cells_.cell_begin(c) < cells_.cell_end(c)) cell<Pass>(c, nb, X);
      });
    }
  }

  // The pairs of cell c's particles with its half stencil (CellList::half_segments), pass Pass.
  template <int Pass>
  void cell(std::size_t c, NeighbourList& nb, const double* const* X) {
    NeighbourSegment<D> seg[CellList<D>::max_segments];
    const int nseg = cells_.half_segments(c, seg);
    double seg_h[CellList<D>::max_segments];  // the largest h of each segment's particles
    std::size_t candidates = 0;
    for (int s = 0; s < nseg; ++s) {
      candidates += seg[s].end - seg[s].begin;
      double hs = 0.0;
      for (std::uint32_t t = seg[s].begin; t < seg[s].end; ++t) hs = std::max(hs, h_[t]);
      seg_h[s] = hs;
    }
    nb.reserve(candidates + lanes + 8);  // + the slack of compact()
    for (std::uint32_t k = cells_.cell_begin(c); k < cells_.cell_end(c); ++k) {
      const std::size_t m = collect(k, seg, nseg, seg_h, nb, X);
      const std::size_t m_padded = (m + lanes - 1) / lanes * lanes;
      std::size_t* const NJ = nb.j.data();
      double* NDX[D];
      for (int d = 0; d < D; ++d) NDX[d] = nb.dx[d].data();
      const double* const NR2 = nb.r2.data();
      if constexpr (Pass == 1) pair1(k, NJ, NR2, NDX, nb, m, m_padded);
      else pair2(k, NJ, NR2, NDX, nb, m, m_padded);
    }
  }

  // Particle k's neighbour list: its half-stencil candidates (after k in its own cell)
  // compacted to those within support × max(h_k, the segment's largest h), across a periodic
  // seam with k's image; padded to the vector width with the padding record at support × h_max
  // (all its terms exactly 0: the vector loops run no remainder). Returns the pair count.
  std::size_t collect(std::uint32_t k, const NeighbourSegment<D>* seg, int nseg, const double* seg_h,
                      NeighbourList& nb, const double* const* X) const {
    double* ND[D];
    for (int d = 0; d < D; ++d) ND[d] = nb.dx[d].data();
    const double hk = f_[k].h;
    std::size_t m = 0;
    for (int s = 0; s < nseg; ++s) {
      double xs[D];
      for (int d = 0; d < D; ++d) xs[d] = Periodic ? X[d][k] - seg[s].shift[d] : X[d][k];
      const double reach = Kernel::support * std::max(hk, seg_h[s]);
      m = compact<D>(xs, X, s == 0 ? k + 1 : seg[s].begin, seg[s].end, reach * reach, m, nb.j.data(), nb.r2.data(), ND);
    }
    pad(nb, m);
    return m;
  }

  // A list of m pairs padded to the vector width with the padding record at support × h_max.
  void pad(NeighbourList& nb, std::size_t m) const {
    const double r = Kernel::support * h_max_;
    for (std::size_t t = m; t < (m + lanes - 1) / lanes * lanes; ++t) {
      nb.j[t] = f_.size() - 1;
      nb.r2[t] = r * r;
      for (int d = 0; d < D; ++d) nb.dx[d][t] = 0.0;
    }
  }

  // Pass 1 of particle k over its list: F(r, h_i), F(r, h_j), ∂W/∂h_i, ∂W/∂h_j once per pair.
  void pair1(std::size_t k, const std::size_t* NJ, const double* NR2, double* const* NDX, NeighbourList& nb,
             std::size_t m, std::size_t m_padded) {
    const Near pi = near_[k];
    double* T0 = nb.term[0].data();
    double* T1 = nb.term[1].data();
    double* TC[curl_components];
    for (int a = 0; a < curl_components; ++a) TC[a] = nb.term[2 + a].data();
    const Near* P = near_.data();
    double dwdh = 0.0, div = 0.0, c0 = 0.0, c1 = 0.0, c2 = 0.0;
#pragma omp simd SPHARK_MODERN_SIMDLEN reduction(+ : dwdh, div, c0, c1, c2)
    for (std::size_t t = 0; t < m_padded; ++t) {
      const Near& pj = P[NJ[t]];
      const double r = std::sqrt(NR2[t]), inv_r = 1.0 / r;
      const double qi = clamp_q(r, pi.inv_h), qj = clamp_q(r, pj.inv_h);
      const double gi = Kernel::loop_gradient_over_q(qi, pi.h, inv_r);
      const double gj = Kernel::loop_gradient_over_q(qj, pj.h, inv_r);
      const double Fi = pi.gnorm * gi, Fj = pj.gnorm * gj;
      const double dhi = -pi.dnorm * (D * Kernel::shape(qi) + qi * qi * gi);
      const double dhj = -pj.dnorm * (D * Kernel::shape(qj) + qj * qj * gj);
      double vij[D], vr = 0.0;
      for (int d = 0; d < D; ++d) {
        vij[d] = pi.v[d] - pj.v[d];
        vr += vij[d] * NDX[d][t];
      }
      // u_ij × r_ij: the same for j (u_ji × r_ji).
      double cr[3] = {0.0, 0.0, 0.0};
      if constexpr (D == 2) cr[0] = vij[0] * NDX[1][t] - vij[1] * NDX[0][t];
      if constexpr (D == 3) {
        cr[0] = vij[1] * NDX[2][t] - vij[2] * NDX[1][t];
        cr[1] = vij[2] * NDX[0][t] - vij[0] * NDX[2][t];
        cr[2] = vij[0] * NDX[1][t] - vij[1] * NDX[0][t];
      }
      const double mj = pj.m;
      dwdh += mj * dhi;
      div += mj * (Fi * vr);
      c0 += mj * (Fi * cr[0]);
      if constexpr (D == 3) {
        c1 += mj * (Fi * cr[1]);
        c2 += mj * (Fi * cr[2]);
      }
      T0[t] = dhj;
      T1[t] = Fj * vr;
      for (int a = 0; a < curl_components; ++a) TC[a][t] = Fj * cr[a];
    }
    const double mi = pi.m;
    Sums1* S = s1_.data();
    std::size_t t0 = 0;
#if defined(SPHARK_KERNEL_AVX2) || defined(SPHARK_KERNEL_AVX512)
    // 3D: j's share four lanes at a time, each lane the scalar loop's own m_i · term + sum
    // (bitwise the same; measured 5-8% faster in 3D, 2-8% slower in 2D, where it is not used).
    if constexpr (D == 3) {
      static_assert(offsetof(Sums1, div) == sizeof(double) && offsetof(Sums1, curl) == 2 * sizeof(double));
      for (; t0 < m; ++t0) {
        Sums1& sj = S[NJ[t0]];
        fma4(&sj.dwdh, mi, mi, mi, mi, T0[t0], T1[t0], TC[0][t0], TC[1][t0]);
        sj.curl[2] += mi * TC[2][t0];
      }
    }
#endif
    for (std::size_t t = t0; t < m; ++t) {
      Sums1& sj = S[NJ[t]];
      sj.dwdh += mi * T0[t];
      sj.div += mi * T1[t];
      for (int a = 0; a < curl_components; ++a) sj.curl[a] += mi * TC[a][t];
    }
    Sums1& si = S[k];
    si.dwdh += dwdh;
    si.div += div;
    const double ci[3] = {c0, c1, c2};
    for (int a = 0; a < curl_components; ++a) si.curl[a] += ci[a];
  }

  // Between the passes, per particle: Ω_i, dρ_i/dt (7'), ∇·u_i, the Balsara factor, p/(Ω ρ²).
  void between_passes(int nthreads) {
    const bool adaptive = params_.scheme.adaptive_h, balsara = params_.scheme.balsara && D > 1;
#pragma omp parallel num_threads(nthreads)
    for (std::size_t part = omp_get_thread_num(); part + 1 < part_k_.size(); part += omp_get_num_threads())
      for (std::size_t k = part_k_[part]; k < part_k_[part + 1]; ++k) {
        Fields& pi = f_[k];
        const Sums1& s = s1_[k];
        // Self term of Σ m_j ∂W_ij/∂h_i: q = 0, −D σ f(0) / h^{D+1}.
        const double dwdh = -near_[k].dnorm * D * Kernel::shape(0.0) * pi.m + s.dwdh;
        // Ω_i: floored at omega_floor. A lattice has Ω ≈ 1; an isolated particle (free
        // boundary, vacuum around) has Ω → 1 − ρ_sum/ρ ≈ 0, where (7')–(9') would divide by ~0;
        // the floor keeps the pair terms finite and changes no symmetry (conservation holds for
        // any positive Ω).
        const double omega = adaptive ? std::max(omega_floor, 1.0 + pi.h / (D * pi.rho) * dwdh) : 1.0;
        drho_[k] = s.div / omega;          // (7')
        divv_[k] = -drho_[k] / pi.rho;     // ∇·u_i = −(dρ_i/dt)/ρ_i
        if (balsara) {
          double c2 = 0.0;
          for (int a = 0; a < curl_components; ++a) c2 += s.curl[a] * s.curl[a];
          const double curl_abs = std::sqrt(c2) / (omega * pi.rho);
          const double dv = std::abs(divv_[k]);
          const double denom = dv + curl_abs + 1e-4 * pi.c / pi.h;
          pi.af *= denom > 0.0 ? dv / denom : 1.0;
        }
        pi.pr2 = pi.p / (omega * pi.rho * pi.rho);
      }
  }

  // Pass 2 of particle k over its list: (9'), (8') and μ for (24).
  void pair2(std::size_t k, const std::size_t* NJ, const double* NR2, double* const* NDX, NeighbourList& nb,
             std::size_t m, std::size_t m_padded) {
    const Fields pi = f_[k];
    double* TG = nb.term[0].data();
    double* TE = nb.term[1].data();
    double* TM = nb.term[2].data();
    const Fields* P = f_.data();
    const double eps = params_.viscosity.epsilon, bor = beta_over_alpha_, au = conductivity_;
    const bool gated = gated_;
    const double theta = half_threshold_;  // θ/2: |Δp| ≤ θ/2 (p_i + p_j)
    const double support2 = Kernel::support * Kernel::support;
    double a0 = 0.0, a1 = 0.0, a2 = 0.0, de = 0.0;
#pragma omp simd SPHARK_MODERN_SIMDLEN reduction(+ : a0, a1, a2, de)
    for (std::size_t t = 0; t < m_padded; ++t) {
      const Fields& pj = P[NJ[t]];
      const double r2 = NR2[t], r = std::sqrt(r2);
      const double hbar = 0.5 * (pi.h + pj.h), rhobar = 0.5 * (pi.rho + pj.rho);
      const double den = r2 + eps * hbar * hbar;
      // One division: w = 1/(r den ρ̄) gives 1/r, 1/den and 1/ρ̄.
      const double w = 1.0 / (r * den * rhobar);
      const double inv_r = w * den * rhobar, inv_den = w * r * rhobar, inv_rhobar = w * r * den;
      const double qi = clamp_q(r, pi.inv_h), qj = clamp_q(r, pj.inv_h);
      const double Fi = pi.gnorm * Kernel::loop_gradient_over_q(qi, pi.h, inv_r);
      const double Fj = pj.gnorm * Kernel::loop_gradient_over_q(qj, pj.h, inv_r);
      const double Fbar = 0.5 * (Fi + Fj);
      double vr = 0.0;
      for (int d = 0; d < D; ++d) vr += (pi.v[d] - pj.v[d]) * NDX[d][t];
      // Π_ij (11)–(12), approaching pairs only (α f = 0 without viscosity: Π = 0).
      const double vr_in = vr < 0.0 ? vr : 0.0;
      const double mu = hbar * vr_in * inv_den;
      const double aij = 0.5 * (pi.af + pj.af), cbar = 0.5 * (pi.c + pj.c);
      const double Pi = (-aij * cbar * mu + bor * aij * mu * mu) * inv_rhobar;
      // (9'): symmetric in i ↔ j (pr2 = p/(Ω ρ²)).
      const double G = (pi.pr2 * Fi + pj.pr2 * Fj) + Pi * Fbar;
      // (8'): the pressure work with each side's own kernel, half the viscous heating each,
      // the conductivity antisymmetric in E_i − E_j.
      const double heat = 0.5 * Pi * Fbar * vr;
      const double vu_price = std::sqrt(std::abs(pi.p - pj.p) * inv_rhobar);
      const bool off = (gated && !((pi.p - pj.p) * (pi.e - pj.e) > 0.0)) ||
                       std::abs(pi.p - pj.p) <= theta * (pi.p + pj.p);
      const double vu = off ? 0.0 : vu_price;
      const double cond = au * vu * (pi.e - pj.e) * inv_rhobar * Fbar * r;
      const double mj = pj.m;
      a0 -= mj * G * NDX[0][t];
      if constexpr (D > 1) a1 -= mj * G * NDX[1][t];
      if constexpr (D > 2) a2 -= mj * G * NDX[2][t];
      de += mj * (pi.pr2 * Fi * vr + heat + cond);
      TG[t] = G;
      TE[t] = pj.pr2 * Fj * vr + heat - cond;
      // −μ of the pairs within support × max(h_i, h_j) (the list holds more: see the top).
      const double hm = pi.h > pj.h ? pi.h : pj.h;
      TM[t] = r2 < support2 * hm * hm ? -mu : 0.0;
    }
    double mu_max = s2_[k].mu_max;
    const double mi = pi.m;
    Sums2* S = s2_.data();
    std::size_t t0 = 0;
#if defined(SPHARK_KERNEL_AVX2) || defined(SPHARK_KERNEL_AVX512)
    // 3D: j's a and dE/dt in one fma4 (lanes: (m_i G) r_d + a_d, m_i · term + dE/dt, as the
    // scalar loop's), μ apart.
    if constexpr (D == 3) {
      static_assert(offsetof(Sums2, de) == D * sizeof(double));
      for (; t0 < m; ++t0) {
        Sums2& sj = S[NJ[t0]];
        const double mg = mi * TG[t0];
        fma4(sj.a, mg, mg, mg, mi, NDX[0][t0], NDX[1][t0], NDX[2][t0], TE[t0]);
        sj.mu_max = TM[t0] > sj.mu_max ? TM[t0] : sj.mu_max;
        mu_max = TM[t0] > mu_max ? TM[t0] : mu_max;
      }
    }
#endif
    for (std::size_t t = t0; t < m; ++t) {
      Sums2& sj = S[NJ[t]];
      for (int d = 0; d < D; ++d) sj.a[d] += mi * TG[t] * NDX[d][t];
      sj.de += mi * TE[t];
      sj.mu_max = TM[t] > sj.mu_max ? TM[t] : sj.mu_max;
      mu_max = TM[t] > mu_max ? TM[t] : mu_max;
    }
    Sums2& si = S[k];
    const double ai[3] = {a0, a1, a2};
    for (int d = 0; d < D; ++d) si.a[d] += ai[d];
    si.de += de;
    si.mu_max = mu_max;
  }

  StepLimits scatter(const PairInput& in, PairOutput& out, int nthreads) {
    const std::size_t n = s2_.size();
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
      const Sums2& s = s2_[k];
      const double alpha = in.alpha ? in.alpha[i] : alpha_max_;
      double a[D];
      for (int d = 0; d < D; ++d) a[d] = s.a[d];
      if (params_.external.any()) params_.external.template add<D>(in.position + i * D, a);
      double a_sq = 0.0;
      for (int d = 0; d < D; ++d) {
        out.dposition[i * D + d] = q.v[d];
        out.dvelocity[i * D + d] = a[d];
        a_sq += a[d] * a[d];
      }
      out.ddensity[i] = drho_[k];
      out.denergy[i] = s.de;
      if (sw) {
        const double source = std::max(-divv_[k], 0.0) * (amax - alpha);
        out.dalpha[i] = -(alpha - amin) * sigma * q.c / q.h + source;
      }
      const std::uint8_t criteria = mask ? mask[i] : std::uint8_t{limit_both};
      // (23) and (24) with the particle's own h and α (β scaled as in Π).
      if ((criteria & limit_force) && a_sq > 0.0) min_force = std::min(min_force, std::sqrt(q.h / std::sqrt(a_sq)));
      if (criteria & limit_signal) {
        const double al = params_.viscosity.enabled ? alpha : 0.0;
        min_signal = std::min(min_signal, q.h / (q.c + 1.2 * (al * q.c + beta_ratio * al * s.mu_max)));
      }
    }
    return StepLimits{min_force, min_signal};
  }

  // Ω below this is taken as this (see between_passes).
  static constexpr double omega_floor = 0.1;
  // Neighbour lists are padded to a multiple of this (the vector loops' width); 1D: none.
  static constexpr std::size_t lanes = D == 1 ? 1 : SPHARK_MODERN_LANES;

  PhysicsParameters params_;
  bool gated_ = false;
  double half_threshold_ = 0.0;
  double alpha_max_ = 1.0, beta_over_alpha_ = 2.0, conductivity_ = 0.0, h_max_ = 0.0, h_cell_ = 0.0;
  CellList<D> cells_;
  AlignedVector<Fields> f_;
  AlignedVector<Near> near_;
  std::array<AlignedVector<double>, D> x_;
  std::vector<Sums1> s1_;
  std::vector<Sums2> s2_;
  std::vector<double> h_;  // f_[k].h again, contiguous (the compaction radius of a segment)
  std::vector<double> drho_, divv_;
  std::vector<NeighbourList> lists_;  // per thread
  std::vector<std::uint32_t> outliers_;  // set_aside_outliers()
  std::array<std::vector<double>, D> outlier_x_;
};

template <int D, class Kernel>
std::unique_ptr<PairLoop> make_modern_for_dimension(const PhysicsParameters& p) {
  bool periodic = false;
  for (int d = 0; d < D; ++d) periodic = periodic || p.wraps[d];
  if (periodic) return std::make_unique<ModernTraversal<D, Kernel, true>>(p);
  return std::make_unique<ModernTraversal<D, Kernel, false>>(p);
}

}  // namespace

template <template <int> class Kernel>
std::unique_ptr<PairLoop> make_modern(const PhysicsParameters& p) {
  switch (p.dimension) {
    case 1: return make_modern_for_dimension<1, Kernel<1>>(p);
    case 2: return make_modern_for_dimension<2, Kernel<2>>(p);
    case 3: return make_modern_for_dimension<3, Kernel<3>>(p);
    default: throw std::invalid_argument("make_pair_loop: dimension must be 1, 2 or 3");
  }
}

}  // namespace sphark::hydro::SPHARK_KERNEL_ISA

#include "pair_isa_end.hpp"
