// What the pair loops of one instruction set share (pair_traversal.hpp, the paper scheme's;
// modern_traversal.hpp, the modern scheme's): the target region, the cache-aligned scratch, the
// compaction of a particle's candidates to the pairs inside a radius, and the two-colour slab
// schedule. Included by those two headers, once per translation unit, with SPHARK_KERNEL_ISA
// naming the namespace (see pair_traversal.hpp); the including header closes the target region
// at its end with pair_isa_end.hpp. Everything it includes comes before the target pragma:
// shared inline code stays baseline.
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

// Per-thread list of the accepted neighbours of one particle (compaction → pair terms), with
// Terms per-pair values a pair loop keeps from its vector pass for its scalar one.
template <int D, int Terms>
struct PairList {
  AlignedVector<std::size_t> j;  // 64-bit like the doubles: a vector of 4 pairs is one AVX2 register
  AlignedVector<double> r2;
  std::array<AlignedVector<double>, D> dx;
  std::array<AlignedVector<double>, Terms> term;
  void reserve(std::size_t m) {
    if (j.size() >= m) return;
    m = std::max<std::size_t>(m, 2 * j.size());
    j.resize(m);
    r2.resize(m);
    for (auto& v : dx) v.resize(m);
    for (auto& v : term) v.resize(m);
  }
};


// The slab schedule of a symmetric pair loop (pair_traversal.hpp, pair_loop, explains it; a
// traversal derives from this). Slabs of layers of cells of a width fixed by the geometry.
struct SlabPlan {
  // The slabs of the pair loop (pair_traversal.hpp) and their split among the threads: thread t owns
  // the contiguous slabs [part_slab_[t], part_slab_[t + 1]) and their particles
  // [part_k_[t], part_k_[t + 1]) in cell order, in the gather, the pair loop and the scatter:
  // a particle's record and sums stay in one core's cache (with the pair loop's slabs handed
  // out dynamically and the gather split evenly, 2 threads gained 1.5x where the bench's
  // lattice gained 1.9x). The split balances the previous evaluation's time per slab
  // (the particle count at first or when the grid changed). It decides only which thread
  // does a slab, never the order of any sum: results do not depend on it.
  template <int D>
  void plan(const CellList<D>& cells, int nthreads) {
    const std::size_t layers = cells.layer_count(), per_layer = cells.cells_per_layer();
    width_ = std::max<std::size_t>(1, layers / 256);  // geometry only, not threads
    slabs_ = (layers + width_ - 1) / width_;
    auto slab_begin = [&](std::size_t s) { return cells.cell_begin(std::min(layers, s * width_) * per_layer); };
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
    order_slabs(cells.layer_axis_periodic());
  }

  // The order in which the threads run the slabs (the sums' order is the two-colour schedule's,
  // pair_traversal.hpp): thread t runs the slabs of stage 0, then after a barrier those of stage
  // 1, then (stage 2, a periodic layer axis with an odd slab count) after another barrier those
  // of stage 2: slabs_of(t, stage). Each layer receives the pairs of two slabs, its own and the
  // one before (across the seam on a periodic layer axis), in the order of their colours
  // (colour(): even slabs 0, odd 1, the last one 2 when it borders slab 0 across the seam on an
  // odd count). Any order that runs every slab after its neighbours of lower colour, and no
  // two neighbours at once, adds the same terms to every particle in the same order. So a
  // thread runs its own slabs in stage 0 as a wave, 0, 2, 1, 4, 3, …, each odd slab right after
  // the even one above it — the layers they share still in cache — instead of all even slabs
  // and then all odd ones (two passes over the state, from memory at 10⁶ particles); only a
  // slab whose neighbour of lower colour belongs to another thread waits for the barrier of
  // its colour's stage. With one thread nothing waits; the sums are the same as with two.
  void order_slabs(bool periodic_layers) {
    const std::size_t S = slabs_, parts = part_slab_.size() - 1;
    third_ = periodic_layers && S > 1 && S % 2 == 1;
    periodic_layers_ = periodic_layers && S > 1;
    stages_ = third_ ? 3 : 2;
    sequence_.clear();
    sequence_at_.assign(1, 0);
    done_.assign(S, 0);
    for (std::size_t t = 0; t < parts; ++t) {
      const std::size_t a = part_slab_[t], b = part_slab_[t + 1];
      // Ready in stage 0: not run yet, and every neighbour of lower colour this thread's and run.
      auto ready = [&](std::size_t s) {
        if (done_[s]) return false;
        for (const std::size_t nb : {below(s), above(s)})
          if (nb != none && colour(nb) < colour(s) && (nb < a || nb >= b || !done_[nb])) return false;
        return true;
      };
      auto take = [&](std::size_t s) {
        if (!ready(s)) return false;
        done_[s] = 1;
        sequence_.push_back(static_cast<std::uint32_t>(s));
        return true;
      };
      for (std::size_t s = a; s < b; ++s) {
        take(s);
        if (s > a) take(s - 1);  // an odd slab once the even one above it has run
      }
      for (bool more = true; more;) {  // the last slab, across the seam from slab 0
        more = false;
        for (std::size_t s = a; s < b; ++s) more = take(s) || more;
      }
      sequence_at_.push_back(sequence_.size());
      for (int stage = 1; stage < 3; ++stage) {  // the rest wait for their colour's barrier
        for (std::size_t s = a; s < b; ++s)
          if (!done_[s] && colour(s) == stage) sequence_.push_back(static_cast<std::uint32_t>(s));
        sequence_at_.push_back(sequence_.size());
      }
    }
  }

  // Inside a pair loop's parallel region: body(slab) for this thread's slabs in the order of
  // order_slabs(), with a barrier before stages 1 and 2. Every thread calls it (the barriers).
  // The time of each slab is its cost for the next plan().
  template <class Body>
  void each_slab(Body&& body) {
    const std::size_t team = static_cast<std::size_t>(omp_get_num_threads()), parts = part_slab_.size() - 1;
    for (int stage = 0; stage < stages_; ++stage) {
      if (stage > 0) {
#pragma omp barrier
      }
      for (std::size_t part = omp_get_thread_num(); part < parts; part += team)
        for (const std::uint32_t slab : slabs_of(part, stage)) {
          const auto slab_t0 = Clock::now();
          body(slab);
          slab_cost_[slab] = std::chrono::duration<double>(Clock::now() - slab_t0).count();
        }
    }
  }

  struct SlabRange {
    const std::uint32_t *first, *last;
    const std::uint32_t* begin() const { return first; }
    const std::uint32_t* end() const { return last; }
  };
  SlabRange slabs_of(std::size_t part, int stage) const {
    const std::size_t at = 3 * part + static_cast<std::size_t>(stage);
    return {sequence_.data() + sequence_at_[at], sequence_.data() + sequence_at_[at + 1]};
  }

  static constexpr std::size_t none = ~std::size_t{0};
  int colour(std::size_t s) const { return third_ && s == slabs_ - 1 ? 2 : static_cast<int>(s % 2); }
  std::size_t below(std::size_t s) const { return s > 0 ? s - 1 : periodic_layers_ ? slabs_ - 1 : none; }
  std::size_t above(std::size_t s) const { return s + 1 < slabs_ ? s + 1 : periodic_layers_ ? 0 : none; }

  std::size_t width_ = 1, slabs_ = 0;            // slabs of layers (plan())
  std::vector<double> slab_cost_;                // seconds per slab, last evaluation (or particles)
  std::vector<std::size_t> part_slab_, part_k_;  // per thread: slabs and particles owned
  bool third_ = false, periodic_layers_ = false;  // order_slabs()
  int stages_ = 2;
  std::vector<std::uint32_t> sequence_;   // per thread, its slabs of stages 0, 1, 2
  std::vector<std::size_t> sequence_at_;  // where thread t's stage s starts: [3 t + s]
  std::vector<std::uint8_t> done_;
};

}  // namespace
}  // namespace sphark::hydro::SPHARK_KERNEL_ISA
