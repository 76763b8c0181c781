// The SPH right-hand side: SPEC equations (7)–(10) with Monaghan viscosity (11)–(12), the
// cubic spline (6), and the time-step limits (23)–(24), over one SUNDIALS N_Vector.
//
// Symmetric formulation: each unordered pair within the support is evaluated once and added
// to both particles (pair_loop below explains the deterministic two-colour schedule that keeps
// 1 and 2 threads bitwise identical). Pair terms are antisymmetric in i ↔ j (the same P_ij,
// the same ∇W up to sign), so Σ m_i du_i/dt = 0 and Σ m_i (u_i·du_i/dt + dE_i/dt) = 0 to
// round-off.
//
// Included once per instruction set (rhs.cpp: baseline, rhs_avx2.cpp: AVX2 + FMA), each time
// with SPHARK_KERNEL_ISA naming the namespace: the two compilations' own symbols differ, and
// the std templates they instantiate on this file's types (anonymous namespace) stay local.
// The AVX2 compilation is not done with -mavx2: only the code of this file's namespace is
// compiled for AVX2 + FMA (SPHARK_KERNEL_AVX2: a target pragma around it). Shared
// inline code — CellList, std::vector<std::uint32_t>, … — instantiated out of line by either
// compilation is then baseline code in both, and whichever copy the linker keeps runs on any
// x86-64 (with -mavx2 on the whole file, the linker could keep an AVX2 CellList::build and a
// CPU without AVX2 would fault in the baseline Rhs).
#pragma once
#ifndef SPHARK_KERNEL_ISA
#error "define SPHARK_KERNEL_ISA before including rhs_impl.hpp"
#endif
#include "sphark/rhs.hpp"

#include <nvector/nvector_serial.h>
#include <omp.h>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <new>
#include <stdexcept>

#include "sphark/kernel.hpp"  // before the target pragma: shared inline code stays baseline
#include "sphark/neighbours.hpp"
#if defined(SPHARK_KERNEL_AVX2)
#include <immintrin.h>
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif
#endif


namespace sphark::SPHARK_KERNEL_ISA {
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
#else
template <int D>
inline std::size_t compact(const double* xs, const double* const* X, std::size_t b, std::size_t e, double support2,
                           std::size_t m, std::size_t* NJ, double* NR2, double* const* NDX) {
  return compact_scalar<D>(xs, X, b, e, support2, m, NJ, NR2, NDX);
}
#endif

// Compile-time features of the pair loop, chosen once from the scene (DESIGN.md principle 2).
template <bool Viscous, bool Periodic>
struct Features {
  static constexpr bool viscous = Viscous;
  static constexpr bool periodic = Periodic;
};

template <int D, class F>
class SphSystem final : public System {
 public:
  SphSystem(PhysicsParameters p, ParticleConstants c)
      : System(std::move(p), std::move(c), StateLayout{D, 0, 0}), kernel_(params_.h) {
    layout_.n = particles_.mass.size();
    cells_.configure(params_.periodic, params_.domain_min, params_.domain_max, CubicSpline<D>::support * params_.h);
  }

  void set_threads(int threads) override { threads_ = threads; }
  int threads() const override { return threads_; }

  int evaluate(double t, const double* y, double* ydot) override {
    const std::size_t n = layout_.n;
    const double gm1 = params_.gamma - 1.0;
    const double* pos = y + layout_.position();
    const double* vel = y + layout_.velocity();
    const double* rho = y + layout_.density();
    const double* ene = y + layout_.energy();
    // Small systems run on one thread: a parallel region costs microseconds, and on a loaded
    // machine a spinning barrier far more. The result does not depend on it (gather form).
    const int nthreads = n < min_parallel_particles ? 1 : threads_ > 0 ? threads_ : omp_get_max_threads();

    // A state the equations cannot take (SUNDIALS: recoverable, > 0). The lowest index
    // is reported so the message does not depend on the thread count.
    std::size_t bad = n;
#pragma omp parallel for num_threads(nthreads) reduction(min : bad) schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      bool ok = rho[i] > 0.0 && ene[i] >= 0.0 && std::isfinite(rho[i]) && std::isfinite(ene[i]);
      for (int d = 0; d < D; ++d) ok = ok && std::isfinite(pos[i * D + d]) && std::isfinite(vel[i * D + d]);
      if (!ok && i < bad) bad = i;
    }
    if (bad < n) {
      std::string why = !(rho[bad] > 0.0)   ? "density " + std::to_string(rho[bad]) + " <= 0"
                        : !(ene[bad] >= 0.0) ? "internal energy " + std::to_string(ene[bad]) + " < 0"
                                             : "non-finite position, velocity, density or energy";
      if (!std::isfinite(rho[bad]) || !std::isfinite(ene[bad])) why = "non-finite density or energy";
      failure_ = RhsFailure{t, particles_.id[bad], why};
      return 1;
    }

    const auto t0 = Clock::now();
    cells_.build(pos, n, nthreads, /*store_coordinates=*/false);
    plan(nthreads);
    gather(pos, vel, rho, ene, gm1, nthreads);
    const auto t1 = Clock::now();
    pair_loop(nthreads);
    const auto t2 = Clock::now();
    const StepLimits lim = params_.external.any() ? scatter<true>(pos, vel, ydot, nthreads)
                                                  : scatter<false>(pos, vel, ydot, nthreads);
    const auto t3 = Clock::now();
    profile_.build_seconds += std::chrono::duration<double>(t1 - t0).count();
    profile_.pair_seconds += std::chrono::duration<double>(t2 - t1).count();
    profile_.total_seconds += std::chrono::duration<double>(t3 - t0).count();

    limits_ = lim;
    failure_.reset();
    ++evaluations_;
    return 0;
  }

 private:
  // Per-particle quantities in cell order, one record per particle (one cache line in 2D):
  // what a neighbour j contributes to the pair terms of (7)–(12). Positions are kept apart,
  // one array per axis (x_), for the vector compaction.
  struct alignas(D == 2 ? 64 : 16) Particle {
    double v[D];
    double m, rho;
    double pr2;  // p/ρ² with p of (10)
    double c;    // sound speed sqrt(γ p/ρ)
  };
  // The sums of (7)–(9) and max_j |μ_ij| of (24) for one particle, in cell order.
  struct Accumulator {
    double a[D];
    double drho, de, mu_max;
  };

  void gather(const double* pos, const double* vel, const double* rho, const double* ene, double gm1,
              int nthreads) {
    const std::size_t n = layout_.n;
    // Scratch grows once and is reused (no allocation after the first call of a given n).
    // One record more than particles: P[n] is the padding neighbour of pair_loop (m = 0 at
    // the edge of the support, so all its terms are exactly 0).
    if (part_.size() != n + 1) part_.resize(n + 1);
    for (auto& x : x_)
      if (x.size() != n + 4) x.assign(n + 4, 0.0);  // + 3 readable past the last (compact())
    {
      Particle& pad = part_[n];
      for (int d = 0; d < D; ++d) pad.v[d] = 0.0;
      pad.m = 0.0;
      pad.rho = 1.0;
      pad.pr2 = pad.c = 0.0;
    }
    if (acc_.size() != n) acc_.resize(n);
    const auto& order = cells_.order();
    Particle* P = part_.data();
    Accumulator* A = acc_.data();
    const double* mass = particles_.mass.data();
    const double gamma = params_.gamma;
#pragma omp parallel num_threads(nthreads)
    for (std::size_t part = omp_get_thread_num(); part + 1 < part_k_.size(); part += omp_get_num_threads())
    for (std::size_t k = part_k_[part]; k < part_k_[part + 1]; ++k) {
      const std::size_t i = order[k];
      Particle& p = P[k];
      for (int d = 0; d < D; ++d) {
        x_[d][k] = F::periodic ? cells_.wrap(d, pos[i * D + d]) : pos[i * D + d];
        p.v[d] = vel[i * D + d];
      }
      p.m = mass[i];
      p.rho = rho[i];
      const double pi = gm1 * rho[i] * ene[i];  // (10)
      p.pr2 = pi / (rho[i] * rho[i]);
      p.c = std::sqrt(gamma * pi / rho[i]);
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

  // Per-thread list of the accepted neighbours of one particle (compaction → physics).
  struct NeighbourList {
    AlignedVector<std::size_t> j;  // 64-bit like the doubles: a vector of 4 pairs is one AVX2 register
    AlignedVector<double> r2;
    std::array<AlignedVector<double>, D> dx;
    AlignedVector<double> fvr, fp, fpvr, mu;  // pair scalars, pass A → pass B
    void reserve(std::size_t m) {
      if (j.size() >= m) return;
      m = std::max<std::size_t>(m, 2 * j.size());
      j.resize(m);
      r2.resize(m);
      for (auto& v : dx) v.resize(m);
      for (auto* v : {&fvr, &fp, &fpvr, &mu}) v->resize(m);
    }
  };

  // Symmetric pair loop: each unordered pair {i, j} with r_ij < 2h is evaluated once (the
  // half stencil of the cell list) and its terms are added to both particles, with the sign
  // of the antisymmetric ∇W. Deterministic schedule: the layers of cells (CellList) are
  // grouped into slabs of a width fixed by the geometry; a slab's pairs reach only itself and
  // the first layer of the next slab, so all even slabs run concurrently, then all odd ones
  // (and, on a periodic layer axis with an odd slab count, the last slab alone). Within a
  // slab one thread walks its cells in order, so every particle receives its contributions
  // in one fixed order whatever the thread count: 1 and 2 threads are bitwise identical.
  void pair_loop(int nthreads) {
    const double h = params_.h;
    const double support2 = (CubicSpline<D>::support * h) * (CubicSpline<D>::support * h);
    const double inv_h = kernel_.inv_h, g_norm = kernel_.g_norm;
    const double alpha = params_.viscosity.alpha, beta = params_.viscosity.beta;
    const double eps_h2 = params_.viscosity.epsilon * h * h;
    const std::size_t layers = cells_.layer_count(), per_layer = cells_.cells_per_layer();
    const std::size_t width = width_, slabs = slabs_;
    const bool third = cells_.layer_axis_periodic() && slabs > 1 && slabs % 2 == 1;
    if (lists_.size() < static_cast<std::size_t>(nthreads)) lists_.resize(nthreads);
    Particle* const P = part_.data();
    const double* X[D];
    for (int d = 0; d < D; ++d) X[d] = x_[d].data();
    Accumulator* const A = acc_.data();

#pragma omp parallel num_threads(nthreads)
    {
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
            nb.reserve(candidates + lanes + 4);  // + the slack of compact()
            std::size_t* NJ = nb.j.data();
            double* NR2 = nb.r2.data();
            double* NDX[D];
            for (int d = 0; d < D; ++d) NDX[d] = nb.dx[d].data();

            for (std::uint32_t k = kb; k < ke; ++k) {
              const Particle pi = P[k];
              double xi[D];
              for (int d = 0; d < D; ++d) xi[d] = X[d][k];
              // The candidates of the half stencil compacted, branch-free, to the pairs inside
              // the support (r < 2h). Across a periodic seam r_ij uses j's image (26).
              std::size_t m = 0;
              for (int s = 0; s < nseg; ++s) {
                double xs[D];
                for (int d = 0; d < D; ++d) xs[d] = F::periodic ? xi[d] - seg[s].shift[d] : xi[d];
                const std::size_t b = s == 0 ? k + 1 : seg[s].begin, e = seg[s].end;
                m = compact<D>(xs, X, b, e, support2, m, NJ, NR2, NDX);
              }
              // Padded to a multiple of the vector width with the padding record P[n] at
              // r = 2h (W' = 0: Fk = 0, r_ij = 0, m_j = 0, so every term below is exactly
              // zero): pass A then runs no scalar remainder, which with ~10 pairs per particle
              // cost as much as its vector part. Pass B and the μ maximum stop at m.
              const std::size_t m_padded = (m + lanes - 1) / lanes * lanes;
              for (std::size_t t = m; t < m_padded; ++t) {
                NJ[t] = layout_.n;
                NR2[t] = support2;
                for (int d = 0; d < D; ++d) NDX[d][t] = 0.0;
              }

              // (6)–(12) once per pair. Pass A, vectorisable: the pair scalars and i's sums.
              double drho = 0.0, de = 0.0, mu_max = 0.0;
              double a0 = 0.0, a1 = 0.0, a2 = 0.0;
              double* S_fvr = nb.fvr.data();  // Fk u_ij·r_ij
              double* S_fp = nb.fp.data();    // Fk P_ij
              double* S_fpvr = nb.fpvr.data();  // Fk P_ij u_ij·r_ij
              double* S_mu = nb.mu.data();    // |μ_ij| of approaching pairs
#pragma omp simd reduction(+ : drho, de, a0, a1, a2)
              for (std::size_t t = 0; t < m_padded; ++t) {
                const Particle& pj = P[NJ[t]];
                const double r2 = NR2[t];
                // ∇_i W_ij = Fk r_ij with Fk = (1/r) dW/dr of (6); h/r = 1/q.
                // One division per pair: with viscosity w = 1/(r (r² + εh²) ρ̄) gives both 1/r
                // and z = 1/((r² + εh²) ρ̄) of (11)–(12).
                const double r = std::sqrt(r2);
                double inv_r, z = 0.0, den = 0.0, rhobar = 0.0;
                if constexpr (F::viscous) {
                  den = r2 + eps_h2;
                  rhobar = 0.5 * (pi.rho + pj.rho);
                  const double w = 1.0 / (r * den * rhobar);
                  inv_r = w * den * rhobar;
                  z = w * r;
                } else {
                  inv_r = 1.0 / r;
                }
                const double q = r * inv_h;
                const double two_q = 2.0 - q;
                const double inner = static_cast<double>(q < 1.0);  // a blend, not a branch
                const double Fk = g_norm * (inner * (-3.0 + 2.25 * q) + (1.0 - inner) * (-0.75 * two_q * two_q * h * inv_r));
                double dx[D];  // r_ij
                for (int d = 0; d < D; ++d) dx[d] = NDX[d][t];
                double vr = 0.0;  // u_ij · r_ij (symmetric in i ↔ j)
                for (int d = 0; d < D; ++d) vr += (pi.v[d] - pj.v[d]) * dx[d];
                double Pij = pi.pr2 + pj.pr2;  // p_i/ρ_i² + p_j/ρ_j²
                double mu_abs = 0.0;
                if constexpr (F::viscous) {
                  // (12) μ_ij = h u_ij·r_ij / (r² + εh²) and (11) Π_ij = (−α c̄ μ + β μ²)/ρ̄, only
                  // for approaching pairs.
                  const double vr_in = vr < 0.0 ? vr : 0.0;  // approaching pairs only; else Π = 0
                  const double mu = h * vr_in * z * rhobar;
                  const double cbar = 0.5 * (pi.c + pj.c);
                  Pij += mu * (beta * mu - alpha * cbar) * z * den;
                  mu_abs = -mu;
                }
                const double fvr = Fk * vr, fp = Fk * Pij;
                S_fvr[t] = fvr;
                const double fpvr = fp * vr;
                S_fp[t] = fp;
                S_fpvr[t] = fpvr;
                S_mu[t] = mu_abs;
                const double mj = pj.m;
                drho += mj * fvr;   // (7)
                de += mj * fpvr;    // (8), ½ applied in scatter
                a0 -= mj * fp * dx[0];  // (9)
                if constexpr (D > 1) a1 -= mj * fp * dx[1];
                if constexpr (D > 2) a2 -= mj * fp * dx[2];
              }
              if constexpr (F::viscous)
                for (std::size_t t = 0; t < m; ++t) mu_max = S_mu[t] > mu_max ? S_mu[t] : mu_max;
              // Pass B: the same terms for j (∇_j W_ji = −∇_i W_ij; u_ji·r_ji = u_ij·r_ij).
              const double mi = pi.m;
              for (std::size_t t = 0; t < m; ++t) {
                Accumulator& aj = A[NJ[t]];
                const double fvr = S_fvr[t], fp = S_fp[t];
                aj.drho += mi * fvr;
                aj.de += mi * S_fpvr[t];
                for (int d = 0; d < D; ++d) aj.a[d] += mi * fp * NDX[d][t];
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

  // Back to the state order: dr/dt = u, du/dt (9) plus external forces, dρ/dt (7), dE/dt (8);
  // then the step limits (23)–(24) of every particle, reduced with min (order-independent).
  template <bool External>
  StepLimits scatter(const double* pos, const double* vel, double* ydot, int nthreads) {
    const auto& order = cells_.order();
    double* dpos = ydot + layout_.position();
    double* dvel = ydot + layout_.velocity();
    double* drho = ydot + layout_.density();
    double* dene = ydot + layout_.energy();
    const double h = params_.h;
    // (24) uses the viscosity coefficients of the scheme actually run.
    const double alpha_cfl = F::viscous ? params_.viscosity.alpha : 0.0;
    const double beta_cfl = F::viscous ? params_.viscosity.beta : 0.0;
    const Accumulator* A = acc_.data();
    const Particle* P = part_.data();
    double min_force = std::numeric_limits<double>::infinity();
    double min_courant = std::numeric_limits<double>::infinity();
#pragma omp parallel num_threads(nthreads) reduction(min : min_force, min_courant)
    for (std::size_t part = omp_get_thread_num(); part + 1 < part_k_.size(); part += omp_get_num_threads())
    for (std::size_t k = part_k_[part]; k < part_k_[part + 1]; ++k) {
      const std::size_t i = order[k];
      double a[D];
      for (int d = 0; d < D; ++d) a[d] = A[k].a[d];
      if constexpr (External) params_.external.template add<D>(pos + i * D, a);
      double a_sq = 0.0;
      for (int d = 0; d < D; ++d) {
        dpos[i * D + d] = vel[i * D + d];  // dr/dt = u
        dvel[i * D + d] = a[d];
        a_sq += a[d] * a[d];
      }
      drho[i] = A[k].drho;
      dene[i] = 0.5 * A[k].de;  // the ½ of (8)
      // (23) force criterion and (24) Courant–viscous criterion of this particle.
      if (a_sq > 0.0) min_force = std::min(min_force, std::sqrt(h / std::sqrt(a_sq)));
      const double c = P[k].c;
      min_courant = std::min(min_courant, h / (c + 1.2 * (alpha_cfl * c + beta_cfl * A[k].mu_max)));
    }
    return StepLimits{min_force, min_courant};
  }

  static constexpr std::size_t min_parallel_particles = 4096;
  // Neighbour lists are padded to a multiple of this (4 doubles: one AVX2 vector). Not in 1D:
  // with ~2 pairs per particle the padding would double the work (measured: 1D 20% slower).
  static constexpr std::size_t lanes = D == 1 ? 1 : 4;

  CubicSpline<D> kernel_;
  CellList<D> cells_;
  int threads_ = 0;
  AlignedVector<Particle> part_;
  std::array<AlignedVector<double>, D> x_;
  AlignedVector<Accumulator> acc_;
  std::vector<NeighbourList> lists_;
  std::size_t width_ = 1, slabs_ = 0;         // slabs of layers (plan())
  std::vector<double> slab_cost_;             // seconds per slab, last evaluation (or particles)
  std::vector<std::size_t> part_slab_, part_k_;  // per thread: slabs and particles owned
};

template <int D>
std::unique_ptr<System> make_for_dimension(PhysicsParameters p, ParticleConstants c) {
  bool periodic = false;
  for (int d = 0; d < D; ++d) periodic = periodic || p.periodic[d];
  const bool viscous = p.viscosity.enabled;
  if (viscous && periodic) return std::make_unique<SphSystem<D, Features<true, true>>>(std::move(p), std::move(c));
  if (viscous) return std::make_unique<SphSystem<D, Features<true, false>>>(std::move(p), std::move(c));
  if (periodic) return std::make_unique<SphSystem<D, Features<false, true>>>(std::move(p), std::move(c));
  return std::make_unique<SphSystem<D, Features<false, false>>>(std::move(p), std::move(c));
}

}  // namespace

// The specialisation for this scene, compiled for this translation unit's instruction set.
std::unique_ptr<System> make_system_for(PhysicsParameters p, ParticleConstants c) {
  switch (p.dimension) {
    case 1: return make_for_dimension<1>(std::move(p), std::move(c));
    case 2: return make_for_dimension<2>(std::move(p), std::move(c));
    case 3: return make_for_dimension<3>(std::move(p), std::move(c));
    default: throw std::invalid_argument("make_system: dimension must be 1, 2 or 3");
  }
}

}  // namespace sphark::SPHARK_KERNEL_ISA

#if defined(SPHARK_KERNEL_AVX2)
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif


