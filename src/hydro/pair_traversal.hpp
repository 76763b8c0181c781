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
// around it. Shared inline code —
// CellList, the pair terms, std::vector<std::uint32_t>, … — instantiated out of line by either
// compilation is then baseline code in both, and whichever copy the linker keeps runs on any
// x86-64 (tests/build/isa_symbols.sh checks the objects).
#pragma once
#ifndef SPHARK_KERNEL_ISA
#error "define SPHARK_KERNEL_ISA before including pair_traversal.hpp"
#endif
#include <omp.h>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <vector>

// Before the target pragma: shared inline code stays baseline.
#include "pair_loop.hpp"
#include "sphark/hydro/pair_terms.hpp"
#include "sphark/kernels/kernels.hpp"
#include "sphark/neighbours/cell_list.hpp"
#if defined(SPHARK_KERNEL_AVX2)
#include <immintrin.h>
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif
#elif defined(SPHARK_KERNEL_AVX512)
#include <immintrin.h>
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512vl,avx512dq,avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
// 256-bit vectors for the compiler's loops (the pair terms, 4 pairs at once: bitwise the AVX2
// build's arithmetic) and 512-bit compaction (below). Measured against 512-bit pair terms padded
// to 8 pairs: with the lattice's ~10 pairs per particle (h = 1.3 dx) the padding made those 3%
// slower than AVX2, this form 4% faster; at 21 pairs (h = 1.84 dx) 9% and 7% faster.
#pragma GCC target("avx512f,avx512vl,avx512dq,avx2,fma,prefer-vector-width=256")
#endif
#endif

namespace sphark::hydro::SPHARK_KERNEL_ISA {
namespace {

using Clock = std::chrono::steady_clock;

// Scratch aligned to a cache line. Also keeps a vectorised loop's split into peeled and
// vector iterations (hence its reduction order) the same for every thread's buffer: the
// result does not depend on which thread ran a cell.
template <class T>
struct CacheAligned {
  using value_type = T;
  static constexpr std::align_val_t alignment{64};
  CacheAligned() = default;
  template <class U>
  CacheAligned(const CacheAligned<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), alignment)); }
  void deallocate(T* p, std::size_t) { ::operator delete(p, alignment); }
  template <class U>
  bool operator==(const CacheAligned<U>&) const { return true; }
};
template <class T>
using AlignedVector = std::vector<T, CacheAligned<T>>;

// Compaction of candidates j ∈ [b, e) of particle i (coordinates xs, image-shifted) to the
// pairs inside the support: appends j, r² and r_ij = x_i − x_j of each pair with r² < support²
// at position m onwards, in order of j; returns the new count. X[d] are the cell-ordered
// coordinates, readable up to e + 3 (the arrays are padded). The AVX2 form tests 4 candidates
// at once and moves the accepted ones to the front with one permutation per vector (it
// writes up to 4 entries past the returned count: the lists have that slack); both forms
// append the same entries.
template <int D>
inline std::size_t compact_scalar(const double* xs, const double* const* X, std::size_t b, std::size_t e,
                                  double support2, std::size_t m, std::size_t* NJ, double* NR2, double* const* NDX) {
  for (std::size_t t = b; t < e; ++t) {
    double r2 = 0.0;
    for (int d = 0; d < D; ++d) {
      const double dxd = xs[d] - X[d][t];
      NDX[d][m] = dxd;
      r2 += dxd * dxd;
    }
    NJ[m] = t;
    NR2[m] = r2;
    m += r2 < support2;
  }
  return m;
}

#if defined(SPHARK_KERNEL_AVX2)
// For each 4-bit mask of accepted lanes, the permutation (as 8 × 32-bit) that moves the
// accepted 64-bit lanes, in order, to the front.
struct CompressTable {
  alignas(32) std::int32_t perm[16][8];
  constexpr CompressTable() : perm{} {
    for (int bits = 0; bits < 16; ++bits) {
      int out = 0;
      for (int lane = 0; lane < 4; ++lane)
        if (bits & (1 << lane)) {
          perm[bits][2 * out] = 2 * lane;
          perm[bits][2 * out + 1] = 2 * lane + 1;
          ++out;
        }
    }
  }
};
inline constexpr CompressTable compress_table{};

template <int D>
inline std::size_t compact(const double* xs, const double* const* X, std::size_t b, std::size_t e, double support2,
                           std::size_t m, std::size_t* NJ, double* NR2, double* const* NDX) {
  const __m256d s2 = _mm256_set1_pd(support2);
  const __m256i lane = _mm256_setr_epi64x(0, 1, 2, 3);
  const __m256i end = _mm256_set1_epi64x(static_cast<long long>(e));
  __m256d xi[D];
  for (int d = 0; d < D; ++d) xi[d] = _mm256_set1_pd(xs[d]);
  for (std::size_t t = b; t < e; t += 4) {
    const __m256i idx = _mm256_add_epi64(_mm256_set1_epi64x(static_cast<long long>(t)), lane);
    __m256d dx[D];
    dx[0] = _mm256_sub_pd(xi[0], _mm256_loadu_pd(X[0] + t));
    __m256d r2 = _mm256_mul_pd(dx[0], dx[0]);
    for (int d = 1; d < D; ++d) {
      dx[d] = _mm256_sub_pd(xi[d], _mm256_loadu_pd(X[d] + t));
      r2 = _mm256_fmadd_pd(dx[d], dx[d], r2);
    }
    const __m256d in = _mm256_and_pd(_mm256_cmp_pd(r2, s2, _CMP_LT_OQ),
                                     _mm256_castsi256_pd(_mm256_cmpgt_epi64(end, idx)));  // and j < e
    const int bits = _mm256_movemask_pd(in);
    const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(compress_table.perm[bits]));
    for (int d = 0; d < D; ++d)
      _mm256_storeu_pd(NDX[d] + m, _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(dx[d]), perm)));
    _mm256_storeu_pd(NR2 + m, _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(r2), perm)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(NJ + m), _mm256_permutevar8x32_epi32(idx, perm));
    m += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(bits)));
  }
  return m;
}
#elif defined(SPHARK_KERNEL_AVX512)
// AVX-512: 8 candidates at once, the accepted lanes moved to the front by vcompresspd (into a
// register, then one store: writes up to 8 entries past the returned count), the last partial
// vector by masked loads. The same entries as the other forms (r² with the same FMA).
template <int D>
inline std::size_t compact(const double* xs, const double* const* X, std::size_t b, std::size_t e, double support2,
                           std::size_t m, std::size_t* NJ, double* NR2, double* const* NDX) {
  const __m512d s2 = _mm512_set1_pd(support2);
  const __m512i lane = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
  __m512d xi[D];
  for (int d = 0; d < D; ++d) xi[d] = _mm512_set1_pd(xs[d]);
  for (std::size_t t = b; t < e; t += 8) {
    const __mmask8 valid = e - t >= 8 ? __mmask8(0xFF) : __mmask8((1u << (e - t)) - 1u);
    const __m512i idx = _mm512_add_epi64(_mm512_set1_epi64(static_cast<long long>(t)), lane);
    __m512d dx[D];
    dx[0] = _mm512_sub_pd(xi[0], _mm512_maskz_loadu_pd(valid, X[0] + t));
    __m512d r2 = _mm512_mul_pd(dx[0], dx[0]);
    for (int d = 1; d < D; ++d) {
      dx[d] = _mm512_sub_pd(xi[d], _mm512_maskz_loadu_pd(valid, X[d] + t));
      r2 = _mm512_fmadd_pd(dx[d], dx[d], r2);
    }
    const __mmask8 in = _mm512_mask_cmp_pd_mask(valid, r2, s2, _CMP_LT_OQ);
    for (int d = 0; d < D; ++d) _mm512_storeu_pd(NDX[d] + m, _mm512_maskz_compress_pd(in, dx[d]));
    _mm512_storeu_pd(NR2 + m, _mm512_maskz_compress_pd(in, r2));
    _mm512_storeu_si512(NJ + m, _mm512_maskz_compress_epi64(in, idx));
    m += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(in)));
  }
  return m;
}
#else
template <int D>
inline std::size_t compact(const double* xs, const double* const* X, std::size_t b, std::size_t e, double support2,
                           std::size_t m, std::size_t* NJ, double* NR2, double* const* NDX) {
  return compact_scalar<D>(xs, X, b, e, support2, m, NJ, NR2, NDX);
}
#endif

#if defined(SPHARK_KERNEL_AVX2) || defined(SPHARK_KERNEL_AVX512)
// acc[0..3] += f[0..3] · g[0..3], lane by lane, in one fused multiply-add (each lane the
// scalar loop's own acc + f·g). A function of its own rather than intrinsics in the pair loop:
// clang compiles an OpenMP region as a function of its own, without the target attribute the
// pragma above gives every function, and refuses vector types there; GCC inlines this.
inline void fma4(double* acc, double f0, double f1, double f2, double f3, double g0, double g1, double g2,
                 double g3) {
  _mm256_storeu_pd(acc, _mm256_fmadd_pd(_mm256_setr_pd(f0, f1, f2, f3), _mm256_setr_pd(g0, g1, g2, g3),
                                        _mm256_loadu_pd(acc)));
}
#endif

// Compile-time features of the pair loop, chosen once from the scene (DESIGN.md principle 2).
template <bool Viscous, bool Periodic>
struct Features {
  static constexpr bool viscous = Viscous;
  static constexpr bool periodic = Periodic;  // some axis wraps (26)
};

template <int D, class Kernel, class F>
class Traversal final : public PairLoop {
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
    cells_.build(in.halo_position, in.n_halo, in.position, in.n, nthreads, /*store_coordinates=*/false);
    plan(nthreads);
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
    const auto& order = cells_.order();
    Fields* P = part_.data();
    Accumulator* A = acc_.data();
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
      p.c = eos.sound_speed_of(rho, pi);
      A[k] = Accumulator{};
    }
  }

  // The slabs of the pair loop (see there) and their split among the threads: thread t owns
  // the contiguous slabs [part_slab_[t], part_slab_[t + 1]) and their particles
  // [part_k_[t], part_k_[t + 1]) in cell order, in the gather, the pair loop and the scatter:
  // a particle's record and sums stay in one core's cache (with the pair loop's slabs handed
  // out dynamically and the gather split evenly, 2 threads gained 1.5x where the bench's
  // lattice gained 1.9x). The split balances the previous evaluation's time per slab
  // (the particle count at first or when the grid changed). It decides only which thread
  // does a slab, never the order of any sum: results do not depend on it.
  void plan(int nthreads) {
    const std::size_t layers = cells_.layer_count(), per_layer = cells_.cells_per_layer();
    width_ = std::max<std::size_t>(1, layers / 256);  // geometry only, not threads
    slabs_ = (layers + width_ - 1) / width_;
    auto slab_begin = [&](std::size_t s) { return cells_.cell_begin(std::min(layers, s * width_) * per_layer); };
    if (slab_cost_.size() != slabs_) {
      slab_cost_.assign(slabs_, 0.0);
      for (std::size_t s = 0; s < slabs_; ++s) slab_cost_[s] = double(slab_begin(s + 1) - slab_begin(s));
    }
    const std::size_t parts = static_cast<std::size_t>(std::max(1, nthreads));
    double total = 0.0;
    for (double c : slab_cost_) total += c;
    part_slab_.assign(parts + 1, slabs_);
    part_slab_[0] = 0;
    double acc = 0.0;
    std::size_t t = 1;
    for (std::size_t s = 0; s < slabs_ && t < parts; ++s) {
      acc += slab_cost_[s];
      while (t < parts && acc >= total * double(t) / double(parts)) part_slab_[t++] = s + 1;
    }
    part_k_.resize(parts + 1);
    for (std::size_t p = 0; p <= parts; ++p) part_k_[p] = slab_begin(part_slab_[p]);
  }

  // Per-thread list of the accepted neighbours of one particle (compaction → pair terms).
  struct NeighbourList {
    AlignedVector<std::size_t> j;  // 64-bit like the doubles: a vector of 4 pairs is one AVX2 register
    AlignedVector<double> r2;
    std::array<AlignedVector<double>, D> dx;
    AlignedVector<double> fvr, fp, fpvr, mu;  // the pair terms, pass A → pass B
    void reserve(std::size_t m) {
      if (j.size() >= m) return;
      m = std::max<std::size_t>(m, 2 * j.size());
      j.resize(m);
      r2.resize(m);
      for (auto& v : dx) v.resize(m);
      for (auto* v : {&fvr, &fp, &fpvr, &mu}) v->resize(m);
    }
  };

  // Symmetric pair loop: each unordered pair {i, j} within the support is evaluated once (the
  // half stencil of the cell list) and its terms are added to both particles, with the sign
  // of the antisymmetric ∇W. Deterministic schedule: the layers of cells (CellList) are
  // grouped into slabs of a width fixed by the geometry; a slab's pairs reach only itself and
  // the first layer of the next slab, so all even slabs run concurrently, then all odd ones
  // (and, on a periodic layer axis with an odd slab count, the last slab alone). Within a
  // slab, cells and particles go in cell order, so every particle receives its contributions
  // in one fixed order whatever the thread count: 1 and 2 threads are bitwise identical.
  void pair_loop(int nthreads) {
    const double support = Kernel::support * params_.h;
    const double support2 = support * support;
    const std::size_t n = acc_.size();
    const std::size_t layers = cells_.layer_count(), per_layer = cells_.cells_per_layer();
    const std::size_t width = width_, slabs = slabs_;
    const bool third = cells_.layer_axis_periodic() && slabs > 1 && slabs % 2 == 1;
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
      for (int phase = 0; phase < (third ? 3 : 2); ++phase) {  // the same on every thread
        if (phase > 0) {
#pragma omp barrier
        }
        for (std::size_t part = omp_get_thread_num(); part + 1 < part_slab_.size(); part += team)
        for (std::size_t slab = part_slab_[part]; slab < part_slab_[part + 1]; ++slab) {
          const bool alone = third && slab == slabs - 1;  // next to slab 0 across the seam
          if (phase == 2 ? !alone : (alone || slab % 2 != static_cast<std::size_t>(phase))) continue;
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
              double* S_fvr = nb.fvr.data();
              double* S_fp = nb.fp.data();
              double* S_fpvr = nb.fpvr.data();
              double* S_mu = nb.mu.data();
#pragma omp simd reduction(+ : drho, de, a0, a1, a2)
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
              }
              if constexpr (F::viscous)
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
    const Fields* P = part_.data();
    const std::uint8_t* mask = in.limit_mask;
    double min_force = std::numeric_limits<double>::infinity();
    double min_signal = std::numeric_limits<double>::infinity();
#pragma omp parallel num_threads(nthreads) reduction(min : min_force, min_signal)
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
      if ((criteria & limit_force) && a_sq > 0.0) min_force = std::min(min_force, std::sqrt(h / std::sqrt(a_sq)));
      if (criteria & limit_signal) {
        const double c = P[k].c;
        min_signal = std::min(min_signal, h / (c + 1.2 * (alpha_cfl * c + beta_cfl * A[k].mu_max)));
      }
    }
    return StepLimits{min_force, min_signal};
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
  std::vector<NeighbourList> lists_;
  std::size_t width_ = 1, slabs_ = 0;         // slabs of layers (plan())
  std::vector<double> slab_cost_;             // seconds per slab, last evaluation (or particles)
  std::vector<std::size_t> part_slab_, part_k_;  // per thread: slabs and particles owned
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

#if defined(SPHARK_KERNEL_AVX2) || defined(SPHARK_KERNEL_AVX512)
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif
