// The SPH right-hand side: SPEC equations (7)–(10) with Monaghan viscosity (11)–(12), the
// cubic spline (6), and the time-step limits (23)–(24), over one SUNDIALS N_Vector.
//
// Gather formulation: each particle sums over its own neighbours, in a fixed order (cell
// order, then the order within a cell from the stable counting sort). A particle's result
// therefore does not depend on how the loop is split among threads: 1 and 2 threads give
// bitwise identical ẏ. Pair terms are antisymmetric in i ↔ j (the same P_ij, the same
// ∇W up to sign), so Σ m_i du_i/dt = 0 and Σ m_i (u_i·du_i/dt + dE_i/dt) = 0 to round-off.
#include "sphark/rhs.hpp"

#include <nvector/nvector_serial.h>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "sphark/kernel.hpp"
#include "sphark/neighbours.hpp"

namespace sphark {
namespace {

using Clock = std::chrono::steady_clock;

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
    std::array<bool, D> per;
    std::array<double, D> lo, hi;
    for (int d = 0; d < D; ++d) {
      per[d] = params_.periodic[d];
      lo[d] = params_.domain_min[d];
      hi[d] = params_.domain_max[d];
    }
    cells_.configure(per, lo, hi, CubicSpline<D>::support * params_.h);
  }

  void set_threads(int threads) override { threads_ = threads; }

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
    cells_.build(pos, n);
    gather(vel, rho, ene, gm1, nthreads);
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
  // Per-particle quantities in cell order: velocity, mass, ρ, p/ρ², c.
  void gather(const double* vel, const double* rho, const double* ene, double gm1, int nthreads) {
    const std::size_t n = layout_.n;
    for (int d = 0; d < D; ++d) v_[d].resize(n);
    m_.resize(n);
    rho_.resize(n);
    pr2_.resize(n);
    c_.resize(n);
    for (int d = 0; d < D; ++d) acc_[d].resize(n);
    drho_.resize(n);
    de_.resize(n);
    mu_max_.resize(n);
    const auto& order = cells_.order();
#pragma omp parallel for num_threads(nthreads) schedule(static)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k];
      for (int d = 0; d < D; ++d) v_[d][k] = vel[i * D + d];
      m_[k] = particles_.mass[i];
      rho_[k] = rho[i];
      const double p = gm1 * rho[i] * ene[i];  // (10)
      pr2_[k] = p / (rho[i] * rho[i]);
      c_[k] = std::sqrt(params_.gamma * p / rho[i]);
    }
  }

  // Per-thread list of the accepted neighbours of one particle (pass 1 → pass 2).
  struct NeighbourList {
    std::vector<std::uint32_t> j;
    std::vector<double> r2;
    std::array<std::vector<double>, D> dx;
    void reserve(std::size_t m) {
      if (j.size() >= m) return;
      j.resize(m);
      r2.resize(m);
      for (auto& v : dx) v.resize(m);
    }
  };

  void pair_loop(int nthreads) {
    const double h = params_.h;
    const double support2 = (CubicSpline<D>::support * h) * (CubicSpline<D>::support * h);
    const double inv_h = kernel_.inv_h, g_norm = kernel_.g_norm;
    const double alpha = params_.viscosity.alpha, beta = params_.viscosity.beta;
    const double eps_h2 = params_.viscosity.epsilon * h * h;
    // (24) uses the viscosity coefficients of the scheme actually run.
    const std::size_t ncell = cells_.cell_count();
    if (lists_.size() < static_cast<std::size_t>(nthreads)) lists_.resize(nthreads);

#pragma omp parallel num_threads(nthreads)
    {
      NeighbourList& nb = lists_[omp_get_thread_num()];
      const double* X[D];
      const double* V[D];
      for (int d = 0; d < D; ++d) {
        X[d] = cells_.coordinate(d).data();
        V[d] = v_[d].data();
      }
      const double* M = m_.data();
      const double* R = rho_.data();
      const double* P2 = pr2_.data();
      const double* C = c_.data();

#pragma omp for schedule(dynamic, 32)
      for (std::size_t c = 0; c < ncell; ++c) {
        const std::uint32_t kb = cells_.cell_begin(c), ke = cells_.cell_end(c);
        if (kb == ke) continue;
        NeighbourSegment<D> seg[CellList<D>::max_segments];
        const int nseg = cells_.neighbour_segments(c, seg);
        std::size_t candidates = 0;
        for (int s = 0; s < nseg; ++s) candidates += seg[s].end - seg[s].begin;
        nb.reserve(2 * candidates);  // accepted pairs + one segment's distances after them
        std::uint32_t* NJ = nb.j.data();
        double* NR2 = nb.r2.data();
        double* NDX[D];
        for (int d = 0; d < D; ++d) NDX[d] = nb.dx[d].data();

        for (std::uint32_t k = kb; k < ke; ++k) {
          double xi[D], vi[D];
          for (int d = 0; d < D; ++d) {
            xi[d] = X[d][k];
            vi[d] = V[d][k];
          }
          // Pass 1: the candidates of the neighbour cells, compacted to the pairs inside the
          // support (r < 2h): distances first (a contiguous, vectorisable loop), then a
          // branch-free compaction. The self pair is dropped (it adds exactly 0).
          std::size_t m = 0;
          for (int s = 0; s < nseg; ++s) {
            double xs[D];
            for (int d = 0; d < D; ++d) xs[d] = F::periodic ? xi[d] - seg[s].shift[d] : xi[d];
            const std::uint32_t b = seg[s].begin, len = seg[s].end - seg[s].begin;
            double* CR2 = NR2 + m;  // scratch beyond the accepted ones
#pragma omp simd
            for (std::uint32_t t = 0; t < len; ++t) {
              double r2 = 0.0;
              for (int d = 0; d < D; ++d) {
                const double dxd = xs[d] - X[d][b + t];
                r2 += dxd * dxd;
              }
              CR2[t] = r2;
            }
            for (std::uint32_t t = 0; t < len; ++t) {
              const double r2 = CR2[t];
              NJ[m] = b + t;
              NR2[m] = r2;
              // Across a periodic seam r_ij uses j's image: keep it (no shift in pass 2).
              if constexpr (F::periodic)
                for (int d = 0; d < D; ++d) NDX[d][m] = xs[d] - X[d][b + t];
              m += (r2 < support2) & (b + t != k);
            }
          }

          // Pass 2: (6)–(12) over the accepted pairs, branch-free (selects) so it vectorises.
          const double rhoi = R[k], pr2i = P2[k], ci = C[k];
          double drho = 0.0, de = 0.0, mu_max = 0.0;
          double a0 = 0.0, a1 = 0.0, a2 = 0.0;
#pragma omp simd reduction(+ : drho, de, a0, a1, a2) reduction(max : mu_max)
          for (std::size_t t = 0; t < m; ++t) {
            const std::uint32_t j = NJ[t];
            const double r2 = NR2[t];
            // ∇_i W_ij = Fk r_ij with Fk = (1/r) dW/dr of (6); h/r = 1/q.
            const double inv_r = 1.0 / std::sqrt(r2);
            const double q = r2 * inv_r * inv_h;
            const double two_q = 2.0 - q;
            const double inner = static_cast<double>(q < 1.0);  // 1 for q < 1, else 0 (a blend, not a branch)
            const double Fk = g_norm * (inner * (-3.0 + 2.25 * q) + (1.0 - inner) * (-0.75 * two_q * two_q * h * inv_r));
            double dx[D];  // r_ij
            for (int d = 0; d < D; ++d) dx[d] = F::periodic ? NDX[d][t] : xi[d] - X[d][j];
            double vr = 0.0;  // u_ij · r_ij
            for (int d = 0; d < D; ++d) vr += (vi[d] - V[d][j]) * dx[d];
            double Pij = pr2i + P2[j];  // p_i/ρ_i² + p_j/ρ_j²
            if constexpr (F::viscous) {
              // (12) μ_ij = h u_ij·r_ij / (r² + εh²) and (11) Π_ij = (−α c̄ μ + β μ²)/ρ̄, only
              // for approaching pairs. One division: z = 1/((r² + εh²) ρ̄).
              const double den = r2 + eps_h2;
              const double rhobar = 0.5 * (rhoi + R[j]);
              const double z = 1.0 / (den * rhobar);
              const double mu = h * vr * z * rhobar;
              const double cbar = 0.5 * (ci + C[j]);
              const double Pi = mu * (beta * mu - alpha * cbar) * z * den;
              const double approaching = static_cast<double>(vr < 0.0);
              Pij += approaching * Pi;
              const double mu_abs = -approaching * mu;
              mu_max = std::fmax(mu_max, mu_abs);
            }
            const double mF = M[j] * Fk;
            drho += mF * vr;        // (7)
            de += mF * Pij * vr;    // (8), ½ applied below
            const double f = mF * Pij;
            a0 -= f * dx[0];    // (9)
            if constexpr (D > 1) a1 -= f * dx[1];
            if constexpr (D > 2) a2 -= f * dx[2];
          }
          const double a[3] = {a0, a1, a2};
          for (int d = 0; d < D; ++d) acc_[d][k] = a[d];
          drho_[k] = drho;
          de_[k] = 0.5 * de;
          mu_max_[k] = mu_max;
        }
      }
    }
  }

  // Back to the state order: dr/dt = u, du/dt (9) plus external forces, dρ/dt (7), dE/dt (8);
  // then the step limits (23)–(24) of every particle, reduced with min (order-independent).
  template <bool External>
  StepLimits scatter(const double* pos, const double* vel, double* ydot, int nthreads) {
    const std::size_t n = layout_.n;
    const auto& order = cells_.order();
    double* dpos = ydot + layout_.position();
    double* dvel = ydot + layout_.velocity();
    double* drho = ydot + layout_.density();
    double* dene = ydot + layout_.energy();
    const double h = params_.h;
    // (24) uses the viscosity coefficients of the scheme actually run.
    const double alpha_cfl = F::viscous ? params_.viscosity.alpha : 0.0;
    const double beta_cfl = F::viscous ? params_.viscosity.beta : 0.0;
    double min_force = std::numeric_limits<double>::infinity();
    double min_courant = std::numeric_limits<double>::infinity();
#pragma omp parallel for num_threads(nthreads) schedule(static) reduction(min : min_force, min_courant)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k];
      double a[D];
      for (int d = 0; d < D; ++d) a[d] = acc_[d][k];
      if constexpr (External) params_.external.template add<D>(pos + i * D, a);
      double a_sq = 0.0;
      for (int d = 0; d < D; ++d) {
        dpos[i * D + d] = vel[i * D + d];  // dr/dt = u
        dvel[i * D + d] = a[d];
        a_sq += a[d] * a[d];
      }
      drho[i] = drho_[k];
      dene[i] = de_[k];
      // (23) force criterion and (24) Courant–viscous criterion of this particle.
      if (a_sq > 0.0) min_force = std::min(min_force, std::sqrt(h / std::sqrt(a_sq)));
      min_courant = std::min(min_courant, h / (c_[k] + 1.2 * (alpha_cfl * c_[k] + beta_cfl * mu_max_[k])));
    }
    return StepLimits{min_force, min_courant};
  }

  static constexpr std::size_t min_parallel_particles = 4096;

  CubicSpline<D> kernel_;
  CellList<D> cells_;
  int threads_ = 0;
  std::array<std::vector<double>, D> v_, acc_;
  std::vector<double> m_, rho_, pr2_, c_, drho_, de_, mu_max_;
  std::vector<NeighbourList> lists_;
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

std::unique_ptr<System> make_system(PhysicsParameters params, ParticleConstants constants) {
  if (constants.mass.size() != constants.id.size())
    throw std::invalid_argument("make_system: mass and id arrays differ in length");
  if (!(params.h > 0.0)) throw std::invalid_argument("make_system: smoothing length h must be > 0");
  switch (params.dimension) {
    case 1: return make_for_dimension<1>(std::move(params), std::move(constants));
    case 2: return make_for_dimension<2>(std::move(params), std::move(constants));
    case 3: return make_for_dimension<3>(std::move(params), std::move(constants));
    default: throw std::invalid_argument("make_system: dimension must be 1, 2 or 3");
  }
}

int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  auto* system = static_cast<OdeSystem*>(user_data);
  if (N_VGetLength(y) != static_cast<sunindextype>(system->state_size()) ||
      N_VGetLength(ydot) != static_cast<sunindextype>(system->state_size()))
    return -1;
  try {
    return system->evaluate(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  } catch (...) {
    return -1;  // SUNDIALS: unrecoverable
  }
}

}  // namespace sphark
