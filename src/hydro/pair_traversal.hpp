// The pair sums of SPEC (7)–(12) (src/hydro/pair_loop.hpp): the traversal only. It finds every
// pair within the kernel support with a cell list, calls the pure pair terms of
// include/sphark/hydro/pair_terms.hpp and adds up their contributions; the scatter adds the
// external forces and computes the step limits (23)–(24).
//
// Symmetric formulation: each unordered pair within the support is evaluated once and added
// to both particles (pair_loop below explains the deterministic two-colour schedule that keeps
// 1 and 2 threads bitwise identical).
//
// Included once per kernel and instruction set (pair_loop_*.cpp, which instantiate make<Kernel>
// for their kernel), each time with SPHARK_KERNEL_ISA naming the namespace: the compilations'
// own symbols differ, and the std templates they instantiate on this file's types (anonymous
// namespace) stay local. The AVX2 and AVX-512 compilations are not done with -mavx2 or
// -mavx512f: only the code of this file's namespace is compiled for AVX2 + FMA
// (SPHARK_KERNEL_AVX2) or AVX-512 F/VL/DQ + FMA (SPHARK_KERNEL_AVX512), a target pragma
// around it (pair_isa.hpp, which also holds the compaction, the slab schedule and the neighbour
// list the modern loop shares). Shared inline code — CellList, the pair terms,
// std::vector<std::uint32_t>, … — instantiated out of line by either compilation is then
// baseline code in both, and whichever copy the linker keeps runs on any x86-64
// (tests/build/isa_symbols.sh checks the objects).
#pragma once
// Before the target region: shared inline code stays baseline.
#include "sphark/hydro/pair_terms.hpp"
#include "pair_isa.hpp"

namespace sphark::hydro::SPHARK_KERNEL_ISA {
namespace {

// Compile-time features of the pair loop, chosen once from the scene (DESIGN.md principle 2).
template <bool Viscous, bool Periodic>
struct Features {
  static constexpr bool viscous = Viscous;
  static constexpr bool periodic = Periodic;  // some axis wraps (26)
};

template <int D, class Kernel, class F>
class Traversal final : public PairLoop, private SlabPlan {
 public:
  explicit Traversal(const PhysicsParameters& p) : params_(p), kernel_(p.h) {
    cells_.configure(params_.wraps, params_.domain_min, params_.domain_max, Kernel::support * params_.h);
    constants_.h = params_.h;
    constants_.alpha = params_.viscosity.alpha;
    constants_.beta = params_.viscosity.beta;
    constants_.eps_h2 = params_.viscosity.epsilon * params_.h * params_.h;
  }

  void evaluate(const PairInput& in, PairOutput& out, int threads) override {
    const std::size_t n = in.n_halo + in.n;
    // Small systems run on one thread: a parallel region costs microseconds, and on a loaded
    // machine a spinning barrier far more. The result does not depend on it (gather form).
    const int nthreads = n < min_parallel_particles ? 1 : threads > 0 ? threads : omp_get_max_threads();
    const auto t0 = Clock::now();
    typename CellList<D>::Extent extent;
    cells_.set_extent(input_extent<D>(in, extent));
    cells_.build(in.halo_position, in.n_halo, in.position, in.n, nthreads, /*store_coordinates=*/false, in.order_key);
    plan(cells_, nthreads);
    gather(in, nthreads);
    const auto t1 = Clock::now();
    pair_loop(nthreads);
    const auto t2 = Clock::now();
    out.limits = params_.external.any() ? scatter<true>(in, out, nthreads) : scatter<false>(in, out, nthreads);
    const auto t3 = Clock::now();
    timings.build_seconds += std::chrono::duration<double>(t1 - t0).count();
    timings.pair_seconds += std::chrono::duration<double>(t2 - t1).count();
    timings.scatter_seconds += std::chrono::duration<double>(t3 - t2).count();
  }

 private:
  using Fields = ParticleFields<D>;
  // The sums of (7)–(9) and max_j |μ_ij| of (24) for one particle, in cell order.
  struct Accumulator {
    double a[D];
    double drho, de, mu_max;
  };

  // Per-particle fields in cell order, one record per particle (one cache line in 2D): what a
  // neighbour j contributes to the pair terms. Positions are kept apart, one array per axis
  // (x_), for the vector compaction. Index i < n_halo is halo particle i, else state particle
  // i − n_halo.
  void gather(const PairInput& in, int nthreads) {
    const std::size_t nh = in.n_halo, n = nh + in.n;
    // Scratch grows once and is reused (no allocation after the first call of a given n).
    // One record more than particles: P[n] is the padding neighbour of pair_loop (m = 0 at
    // the edge of the support, so all its terms are exactly 0).
    if (part_.size() != n + 1) part_.resize(n + 1);
    for (auto& x : x_)
      if (x.size() != n + 4) x.assign(n + 4, 0.0);  // + 3 readable past the last (compact())
    {
      Fields& pad = part_[n];
      for (int d = 0; d < D; ++d) pad.v[d] = 0.0;
      pad.m = 0.0;
      pad.rho = 1.0;
      pad.pr2 = pad.c = 0.0;
    }
    if (acc_.size() != n) acc_.resize(n);
    if (c_.size() != n) c_.resize(n);
    const auto& order = cells_.order();
    Fields* P = part_.data();
    Accumulator* A = acc_.data();
    double* C = c_.data();
    const EquationOfState eos = params_.eos;
#pragma omp parallel num_threads(nthreads)
    for (std::size_t part = omp_get_thread_num(); part + 1 < part_k_.size(); part += omp_get_num_threads())
    for (std::size_t k = part_k_[part]; k < part_k_[part + 1]; ++k) {
      const std::size_t i = order[k];
      const bool halo = i < nh;
      const std::size_t j = halo ? i : i - nh;
      const double* pos = halo ? in.halo_position : in.position;
      const double* vel = halo ? in.halo_velocity : in.velocity;
      const double rho = (halo ? in.halo_density : in.density)[j];
      const double ene = (halo ? in.halo_energy : in.energy)[j];
      Fields& p = P[k];
      for (int d = 0; d < D; ++d) {
        x_[d][k] = F::periodic ? cells_.wrap(d, pos[j * D + d]) : pos[j * D + d];
        p.v[d] = vel[j * D + d];
      }
      p.m = (halo ? in.halo_mass : in.mass)[j];
      p.rho = rho;
      const double pi = eos.pressure(rho, ene);  // (10), or the isothermal p = c_s² ρ (eos.hpp)
      p.pr2 = pi / (rho * rho);
      p.c = C[k] = eos.sound_speed_of(rho, pi);
      A[k] = Accumulator{};
    }
  }

  // The neighbour list (pair_isa.hpp) with the pair terms fvr, fp, fpvr, mu (pass A → pass B).
  using NeighbourList = PairList<D, 4>;

  // Symmetric pair loop: each unordered pair {i, j} within the support is evaluated once (the
  // half stencil of the cell list) and its terms are added to both particles, with the sign
  // of the antisymmetric ∇W. Deterministic schedule: the layers of cells (CellList) are
  // grouped into slabs of a width fixed by the geometry; a slab's pairs reach only itself and
  // the first layer of the next slab, so even slabs can run concurrently, and so can odd
  // ones (and, on a periodic layer axis with an odd slab count, the last slab alone); a layer
  // receives its even slab's terms before its odd slab's, whichever thread runs them and
  // whenever (SlabPlan::order_slabs). Within a slab, cells and particles go in cell order, so
  // every particle receives its contributions in one fixed order whatever the thread count:
  // 1 and 2 threads are bitwise identical.
  void pair_loop(int nthreads) {
    const double support = Kernel::support * params_.h;
    const double support2 = support * support;
    const std::size_t n = acc_.size();
    const std::size_t layers = cells_.layer_count(), per_layer = cells_.cells_per_layer();
    const std::size_t width = width_;
    if (lists_.size() < static_cast<std::size_t>(nthreads)) lists_.resize(nthreads);
    Fields* const P = part_.data();
    const double* X[D];
    for (int d = 0; d < D; ++d) X[d] = x_[d].data();
    Accumulator* const A = acc_.data();
    const Kernel kernel_shared = kernel_;
    const PairConstants constants_shared = constants_;

#pragma omp parallel num_threads(nthreads)
    {
      // The thread's own copies: shared ones would be read through the OpenMP region's
      // pointers, which the stores of the loop below may alias as far as the compiler can tell,
      // and the pair loop would not vectorise.
      const Kernel kernel = kernel_shared;
      const PairConstants constants = constants_shared;
      NeighbourList& nb = lists_[omp_get_thread_num()];
      const std::size_t team = static_cast<std::size_t>(omp_get_num_threads());
      // The slabs in the order of SlabPlan::order_slabs() (pair_isa.hpp; SlabPlan::each_slab
      // written out: the pair terms vectorise in this form).
      for (int stage = 0; stage < stages_; ++stage) {  // the same on every thread
        if (stage > 0) {
#pragma omp barrier
        }
        for (std::size_t part = omp_get_thread_num(); part + 1 < part_slab_.size(); part += team)
        for (const std::uint32_t slab : slabs_of(part, stage)) {
          const auto slab_t0 = Clock::now();
          const std::size_t c_end = std::min(layers, (slab + 1) * width) * per_layer;
          for (std::size_t c = slab * width * per_layer; c < c_end; ++c) {
            const std::uint32_t kb = cells_.cell_begin(c), ke = cells_.cell_end(c);
            if (kb == ke) continue;
            NeighbourSegment<D> seg[CellList<D>::max_segments];
            const int nseg = cells_.half_segments(c, seg);
            std::size_t candidates = 0;
            for (int s = 0; s < nseg; ++s) candidates += seg[s].end - seg[s].begin;
            nb.reserve(candidates + lanes + 8);  // + the slack of compact()
            std::size_t* NJ = nb.j.data();
            double* NR2 = nb.r2.data();
            double* NDX[D];
            for (int d = 0; d < D; ++d) NDX[d] = nb.dx[d].data();

            for (std::uint32_t k = kb; k < ke; ++k) {
              const Fields pi = P[k];
              double xi[D];
              for (int d = 0; d < D; ++d) xi[d] = X[d][k];
              // The candidates of the half stencil compacted, branch-free, to the pairs inside
              // the support. Across a periodic seam r_ij uses j's image (26).
              std::size_t m = 0;
              for (int s = 0; s < nseg; ++s) {
                double xs[D];
                for (int d = 0; d < D; ++d) xs[d] = F::periodic ? xi[d] - seg[s].shift[d] : xi[d];
                const std::size_t b = s == 0 ? k + 1 : seg[s].begin, e = seg[s].end;
                m = compact<D>(xs, X, b, e, support2, m, NJ, NR2, NDX);
              }
              // Padded to a multiple of the vector width with the padding record P[n] at
              // the support radius (F = 0 there, r_ij = 0, m_j = 0, so every contribution
              // below is exactly zero): pass A then runs no scalar remainder, which with ~10
              // pairs per particle cost as much as its vector part. Pass B and the μ maximum
              // stop at m.
              const std::size_t m_padded = (m + lanes - 1) / lanes * lanes;
              for (std::size_t t = m; t < m_padded; ++t) {
                NJ[t] = n;
                NR2[t] = support2;
                for (int d = 0; d < D; ++d) NDX[d][t] = 0.0;
              }

              // Pass A, vectorisable: the pair terms once per pair, and i's sums.
              double drho = 0.0, de = 0.0, mu_max = 0.0;
              double a0 = 0.0, a1 = 0.0, a2 = 0.0;
              double* S_fvr = nb.term[0].data();
              double* S_fp = nb.term[1].data();
              double* S_fpvr = nb.term[2].data();
              double* S_mu = nb.term[3].data();
#pragma omp simd reduction(+ : drho, de, a0, a1, a2) reduction(max : mu_max)
              for (std::size_t t = 0; t < m_padded; ++t) {
                const Fields& pj = P[NJ[t]];
                Separation<D> dx;  // r_ij
                for (int d = 0; d < D; ++d) dx[d] = NDX[d][t];
                const PairTerms terms = pair_terms<F::viscous>(pi, pj, NR2[t], dx, kernel, constants);
                S_fvr[t] = terms.fvr;
                S_fp[t] = terms.fp;
                S_fpvr[t] = terms.fpvr;
                S_mu[t] = terms.mu;
                // i's share: m_j times the terms (pair_terms.hpp).
                const double mj = pj.m;
                drho += mj * terms.fvr;      // (7)
                de += mj * terms.fpvr;       // (8), ½ applied in scatter
                a0 -= mj * terms.fp * dx[0];  // (9)
                if constexpr (D > 1) a1 -= mj * terms.fp * dx[1];
                if constexpr (D > 2) a2 -= mj * terms.fp * dx[2];
                // max_j |μ_ij| of (24): a maximum, the same in any order (the padding's μ is
                // ±0, not above the start 0). In the vector loop: 2–3% faster in 2D and 3D
                // (AVX-512, medians of five alternated bench runs; AVX2 and baseline unchanged).
                // 1D (no lanes) keeps its own loop below: 3% faster there.
                if constexpr (F::viscous && D > 1) mu_max = terms.mu > mu_max ? terms.mu : mu_max;
              }
              if constexpr (F::viscous && D == 1)
                for (std::size_t t = 0; t < m; ++t) mu_max = S_mu[t] > mu_max ? S_mu[t] : mu_max;
              // Pass B: j's share, m_i times the same terms with ∇_j W_ji = −F r_ij (pair_terms.hpp).
              const double mi = pi.m;
              std::size_t t0 = 0;
#if defined(SPHARK_KERNEL_AVX2) || defined(SPHARK_KERNEL_AVX512)
              // 2D: j's a_x, a_y, dρ/dt, dE/dt are adjacent: one fused multiply-add of four lanes,
              // each lane the scalar loop's own (mi·F·r_d, then + a_d; mi·term + sum).
              if constexpr (D == 2) {
                static_assert(offsetof(Accumulator, drho) == 2 * sizeof(double) &&
                              offsetof(Accumulator, de) == 3 * sizeof(double));
                for (; t0 < m; ++t0) {
                  Accumulator& aj = A[NJ[t0]];
                  const double mfp = mi * S_fp[t0];
                  fma4(aj.a, mfp, mfp, mi, mi, NDX[0][t0], NDX[1][t0], S_fvr[t0], S_fpvr[t0]);
                  if constexpr (F::viscous) aj.mu_max = S_mu[t0] > aj.mu_max ? S_mu[t0] : aj.mu_max;
                }
              } else if constexpr (D == 3) {  // a_x, a_y, a_z, dρ/dt together; dE/dt alone
                static_assert(offsetof(Accumulator, drho) == 3 * sizeof(double));
                for (; t0 < m; ++t0) {
                  Accumulator& aj = A[NJ[t0]];
                  const double mfp = mi * S_fp[t0];
                  fma4(aj.a, mfp, mfp, mfp, mi, NDX[0][t0], NDX[1][t0], NDX[2][t0], S_fvr[t0]);
                  aj.de += mi * S_fpvr[t0];
                  if constexpr (F::viscous) aj.mu_max = S_mu[t0] > aj.mu_max ? S_mu[t0] : aj.mu_max;
                }
              }
#endif
              for (std::size_t t = t0; t < m; ++t) {
                Accumulator& aj = A[NJ[t]];
                aj.drho += mi * S_fvr[t];                                    // (7)
                aj.de += mi * S_fpvr[t];                                     // (8)
                for (int d = 0; d < D; ++d) aj.a[d] += mi * S_fp[t] * NDX[d][t];  // (9)
                if constexpr (F::viscous) aj.mu_max = S_mu[t] > aj.mu_max ? S_mu[t] : aj.mu_max;
              }
              const double ai[3] = {a0, a1, a2};
              Accumulator& ak = A[k];
              for (int d = 0; d < D; ++d) ak.a[d] += ai[d];
              ak.drho += drho;
              ak.de += de;
              ak.mu_max = mu_max > ak.mu_max ? mu_max : ak.mu_max;
            }
          }
          // Cost of the slab for the next evaluation's split: its time (only this thread writes
          // it). A count of pairs and particles left thread 0 10% busier in shock_tube_2d.
          slab_cost_[slab] = std::chrono::duration<double>(Clock::now() - slab_t0).count();
        }
      }
    }
  }

  // Back to the state's order: dr/dt = u, du/dt (9) plus external forces, dρ/dt (7), dE/dt (8)
  // (halo particles: dρ/dt and dE/dt if wanted); then the step limits (23)–(24) of the particles
  // the mask selects, reduced with min (order-independent).
  template <bool External>
  StepLimits scatter(const PairInput& in, PairOutput& out, int nthreads) {
    const auto& order = cells_.order();
    const std::size_t nh = in.n_halo;
    const double h = params_.h;
    // (24) uses the viscosity coefficients of the scheme actually run.
    const double alpha_cfl = F::viscous ? params_.viscosity.alpha : 0.0;
    const double beta_cfl = F::viscous ? params_.viscosity.beta : 0.0;
    const Accumulator* A = acc_.data();
    const double* C = c_.data();
    const std::uint8_t* mask = in.limit_mask;
    // h is the same for every particle, and √(h/√a²) falls as a² grows, h/s as s grows — each
    // step correctly rounded, so monotone in floating point too: the minima of (23) and (24)
    // are those of the particle with the largest a², and the largest signal term s, exactly.
    // One square root pair and one division per evaluation instead of per particle.
    double max_a_sq = 0.0, max_signal = -1.0;  // −1: no particle with the criterion (s ≥ 0)
#pragma omp parallel num_threads(nthreads) reduction(max : max_a_sq, max_signal)
    for (std::size_t part = omp_get_thread_num(); part + 1 < part_k_.size(); part += omp_get_num_threads())
    for (std::size_t k = part_k_[part]; k < part_k_[part + 1]; ++k) {
      const std::size_t i = order[k];
      const bool halo = i < nh;
      const std::size_t j = halo ? i : i - nh;
      const double* pos = halo ? in.halo_position : in.position;
      double a[D];
      for (int d = 0; d < D; ++d) a[d] = A[k].a[d];
      if constexpr (External) params_.external.template add<D>(pos + j * D, a);
      double a_sq = 0.0;
      for (int d = 0; d < D; ++d) a_sq += a[d] * a[d];
      if (halo) {
        if (out.halo_ddensity) out.halo_ddensity[j] = A[k].drho;
        if (out.halo_denergy) out.halo_denergy[j] = 0.5 * A[k].de;  // the ½ of (8)
      } else {
        for (int d = 0; d < D; ++d) {
          out.dposition[j * D + d] = in.velocity[j * D + d];  // dr/dt = u
          out.dvelocity[j * D + d] = a[d];
        }
        out.ddensity[j] = A[k].drho;
        out.denergy[j] = 0.5 * A[k].de;  // the ½ of (8)
      }
      const std::uint8_t criteria = mask ? mask[i] : std::uint8_t{limit_both};
      // (23) force criterion and (24) Courant–viscous criterion of this particle.
      if (criteria & limit_force) max_a_sq = std::max(max_a_sq, a_sq);
      if (criteria & limit_signal) {
        const double c = C[k];
        max_signal = std::max(max_signal, c + 1.2 * (alpha_cfl * c + beta_cfl * A[k].mu_max));
      }
    }
    const double inf = std::numeric_limits<double>::infinity();
    return StepLimits{max_a_sq > 0.0 ? std::sqrt(h / std::sqrt(max_a_sq)) : inf, max_signal >= 0.0 ? h / max_signal : inf};
  }

  static constexpr std::size_t min_parallel_particles = 4096;
  // Neighbour lists are padded to a multiple of this (4 doubles: one 256-bit vector). Not in 1D:
  // with ~2 pairs per particle the padding would double the work (measured: 1D 20% slower).
  static constexpr std::size_t lanes = D == 1 ? 1 : 4;

  PhysicsParameters params_;
  Kernel kernel_;
  PairConstants constants_;
  CellList<D> cells_;
  AlignedVector<Fields> part_;
  std::array<AlignedVector<double>, D> x_;
  AlignedVector<Accumulator> acc_;
  // The sound speeds again, in cell order, for the scatter's (24): reading them from the records
  // streamed a 64-byte line per particle for 8 bytes (bench rhs 2D 1e6, one thread, five alternated
  // runs: the scatter 5.8 → 4.2 ns per particle, the Rhs 86.8 → 85.7; bitwise the same).
  AlignedVector<double> c_;
  std::vector<NeighbourList> lists_;
};

template <int D, class Kernel>
std::unique_ptr<PairLoop> make_for_dimension(const PhysicsParameters& p) {
  bool periodic = false;
  for (int d = 0; d < D; ++d) periodic = periodic || p.wraps[d];
  const bool viscous = p.viscosity.enabled;
  if (viscous && periodic) return std::make_unique<Traversal<D, Kernel, Features<true, true>>>(p);
  if (viscous) return std::make_unique<Traversal<D, Kernel, Features<true, false>>>(p);
  if (periodic) return std::make_unique<Traversal<D, Kernel, Features<false, true>>>(p);
  return std::make_unique<Traversal<D, Kernel, Features<false, false>>>(p);
}

}  // namespace

// The specialisation for these parameters, compiled for this translation unit's instruction set.
template <template <int> class Kernel>
std::unique_ptr<PairLoop> make(const PhysicsParameters& p) {
  switch (p.dimension) {
    case 1: return make_for_dimension<1, Kernel<1>>(p);
    case 2: return make_for_dimension<2, Kernel<2>>(p);
    case 3: return make_for_dimension<3, Kernel<3>>(p);
    default: throw std::invalid_argument("make_pair_loop: dimension must be 1, 2 or 3");
  }
}

}  // namespace sphark::hydro::SPHARK_KERNEL_ISA

#include "pair_isa_end.hpp"
