// The SPH Rhs (7)–(12) on random particle clouds: conservation by antisymmetry, independence
// of the particle order and the thread count, and SUNDIALS' return-code contract.
#include <boost/test/unit_test.hpp>
#include <nvector/nvector_serial.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <random>
#include <utility>

#include "sphark/integrate/integrator.hpp"
#include "sphark/integrate/vectors.hpp"
#include "sphark/rhs.hpp"

using namespace sphark;

namespace {

struct Cloud {
  PhysicsParameters params;
  ParticleConstants constants;
  std::vector<double> y;
};

// A jittered lattice with random velocities, densities, energies and masses: every pair
// term of (7)–(9) and both branches of (11) are exercised.
Cloud random_cloud(int D, std::size_t per_axis, unsigned seed, bool periodic) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Cloud c;
  c.params.dimension = D;
  c.params.eos = EquationOfState::ideal_gas(1.4);
  const double dx = 1.0 / double(per_axis);
  c.params.h = 1.3 * dx;
  for (int d = 0; d < D; ++d) {
    c.params.wraps[d] = periodic;
    c.params.domain_min[d] = 0.0;
    c.params.domain_max[d] = 1.0;
  }
  std::size_t n = 1;
  for (int d = 0; d < D; ++d) n *= per_axis;
  StateLayout l{D, n, 0};
  c.y.assign(l.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t rest = i;
    for (int d = 0; d < D; ++d) {
      c.y[l.position() + i * D + d] = (double(rest % per_axis) + 0.5 + 0.3 * u(rng)) * dx;
      rest /= per_axis;
      c.y[l.velocity() + i * D + d] = 0.5 * u(rng);
    }
    c.y[l.density() + i] = 1.0 + 0.5 * u(rng);
    c.y[l.energy() + i] = 1.0 + 0.5 * u(rng);
    c.constants.mass.push_back((1.0 + 0.3 * u(rng)) * std::pow(dx, D));
    c.constants.id.push_back(static_cast<std::int64_t>(i));
  }
  return c;
}

std::vector<double> evaluate(const Cloud& c, int threads = 0) {
  auto sys = make_system(c.params, c.constants);
  sys->set_threads(threads);
  std::vector<double> ydot(c.y.size());
  BOOST_TEST_REQUIRE(sys->evaluate(0.0, c.y.data(), ydot.data()) == 0);
  return ydot;
}

void check_conservation(const Cloud& c) {
  const auto f = evaluate(c);
  const int D = c.params.dimension;
  const StateLayout l{D, c.constants.mass.size(), 0};
  double energy = 0.0, energy_scale = 0.0;
  for (int d = 0; d < D; ++d) {
    double p = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < l.n; ++i) {
      const double term = c.constants.mass[i] * f[l.velocity() + i * D + d];
      p += term;
      scale += std::abs(term);
    }
    // Antisymmetric pair terms: the sum cancels to round-off of the terms' size (1e-12).
    BOOST_TEST(std::abs(p) <= 1e-12 * scale, "D=" << D << " axis " << d << ": Σ m du/dt = " << p << " of " << scale);
  }
  for (std::size_t i = 0; i < l.n; ++i) {
    double ua = 0.0;
    for (int d = 0; d < D; ++d) ua += c.y[l.velocity() + i * D + d] * f[l.velocity() + i * D + d];
    const double term = c.constants.mass[i] * (ua + f[l.energy() + i]);
    energy += term;
    energy_scale += c.constants.mass[i] * (std::abs(ua) + std::abs(f[l.energy() + i]));
  }
  BOOST_TEST(std::abs(energy) <= 1e-12 * energy_scale,
             "D=" << D << ": Σ m (u·du/dt + dE/dt) = " << energy << " of " << energy_scale);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(rhs)

BOOST_AUTO_TEST_CASE(momentum_and_energy_conserved_to_round_off) {
  for (bool periodic : {false, true}) {
    check_conservation(random_cloud(1, 200, 11, periodic));
    check_conservation(random_cloud(2, 24, 12, periodic));
    check_conservation(random_cloud(3, 9, 13, periodic));
  }
}

BOOST_AUTO_TEST_CASE(unchanged_by_reordering_the_particles) {
  for (int D : {1, 2, 3}) {
    const Cloud c = random_cloud(D, D == 1 ? 300 : D == 2 ? 20 : 8, 20 + D, D == 2);
    const auto f = evaluate(c);
    const std::size_t n = c.constants.mass.size();
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), std::mt19937_64(99));
    Cloud p = c;
    const StateLayout l{D, n, 0};
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = perm[k];
      for (int d = 0; d < D; ++d) {
        p.y[l.position() + k * D + d] = c.y[l.position() + i * D + d];
        p.y[l.velocity() + k * D + d] = c.y[l.velocity() + i * D + d];
      }
      p.y[l.density() + k] = c.y[l.density() + i];
      p.y[l.energy() + k] = c.y[l.energy() + i];
      p.constants.mass[k] = c.constants.mass[i];
      p.constants.id[k] = c.constants.id[i];
    }
    const auto g = evaluate(p);
    // The same sums in another order: equal to round-off (1e-12 of the block's largest entry).
    auto check_block = [&](std::size_t off_c, std::size_t off_p, int width) {
      double scale = 0.0;
      for (std::size_t i = 0; i < n * width; ++i) scale = std::max(scale, std::abs(f[off_c + i]));
      for (std::size_t k = 0; k < n; ++k)
        for (int d = 0; d < width; ++d)
          BOOST_TEST(std::abs(g[off_p + k * width + d] - f[off_c + perm[k] * width + d]) <= 1e-12 * scale);
    };
    check_block(l.velocity(), l.velocity(), D);
    check_block(l.density(), l.density(), 1);
    check_block(l.energy(), l.energy(), 1);
  }
}

BOOST_AUTO_TEST_CASE(one_and_two_threads_bitwise_identical) {
  for (int D : {1, 2, 3}) {
    // Above the size at which the Rhs goes parallel (4096 particles).
    const Cloud c = random_cloud(D, D == 1 ? 10000 : D == 2 ? 80 : 20, 30 + D, D != 1);
    const auto f1 = evaluate(c, 1);
    const auto f2 = evaluate(c, 2);
    BOOST_TEST(std::memcmp(f1.data(), f2.data(), f1.size() * sizeof(double)) == 0);
  }
}

BOOST_AUTO_TEST_CASE(one_and_two_threads_bitwise_identical_in_a_strip_with_external_force) {
  // The shock-tube shape: a long free x axis (the layer axis of the symmetric pair loop), a
  // short periodic y axis, a uniform external force; and a periodic square whose layer count
  // is odd (the schedule's third phase).
  for (bool strip : {true, false}) {
    Cloud c = random_cloud(2, 100, 60, true);
    const StateLayout l{2, c.constants.mass.size(), 0};
    if (strip) {
      c.params.wraps = {false, true, false};
      // x ∈ [0, 10): 192 cells of 2h; y ∈ [0, 1) periodic: 19 cells.
      for (std::size_t i = 0; i < l.n; ++i) c.y[l.position() + 2 * i] *= 10.0;
      c.params.domain_max = {10.0, 1.0, 0.0};
      c.params.h *= 2.0;
    } else {
      c.params.h = 1.0 / 59.0;  // floor(1 / 2h) = 29 cells on both periodic axes: 29 layers
    }
    c.params.external.uniform_enabled = true;
    c.params.external.uniform = {0.5, -0.25, 0.0};
    const auto f1 = evaluate(c, 1);
    const auto f2 = evaluate(c, 2);
    BOOST_TEST(std::memcmp(f1.data(), f2.data(), f1.size() * sizeof(double)) == 0);
  }
}

BOOST_AUTO_TEST_CASE(portable_and_avx2_kernels_agree) {
  // The AVX2 build compacts candidates with vector compares and permutations and pads the
  // neighbour lists; the portable build does neither. Same pairs, same terms: equal to
  // round-off (FMA contraction and the lanes' summation order differ; 1e-12 of each block's
  // largest entry, measured ~1e-15). Without AVX2 on this CPU both are the portable kernel.
  for (int D : {1, 2, 3}) {
    for (bool periodic : {false, true}) {
      const Cloud c = random_cloud(D, D == 1 ? 500 : D == 2 ? 40 : 12, 70 + D, periodic);
      const auto fast = evaluate(c, 1);
      setenv("SPHARK_KERNEL", "baseline", 1);
      const auto portable = evaluate(c, 1);
      unsetenv("SPHARK_KERNEL");
      const StateLayout l{D, c.constants.mass.size(), 0};
      for (auto [off, width] : {std::pair{l.velocity(), D}, {l.density(), 1}, {l.energy(), 1}}) {
        double scale = 0.0, diff = 0.0;
        for (std::size_t i = 0; i < l.n * width; ++i) {
          scale = std::max(scale, std::abs(portable[off + i]));
          diff = std::max(diff, std::abs(fast[off + i] - portable[off + i]));
        }
        BOOST_TEST(diff <= 1e-12 * scale, "D=" << D << " periodic " << periodic << ": " << diff << " of " << scale);
      }
    }
  }
}

BOOST_AUTO_TEST_CASE(non_physical_state_is_a_recoverable_failure) {
  Cloud c = random_cloud(2, 10, 40, false);
  const StateLayout l{2, c.constants.mass.size(), 0};
  auto sys = make_system(c.params, c.constants);
  StateVectors vectors;
  N_Vector y = N_VMake_Serial(static_cast<sunindextype>(c.y.size()), c.y.data(), vectors.context());
  N_Vector ydot = N_VNew_Serial(static_cast<sunindextype>(c.y.size()), vectors.context());
  BOOST_TEST(sphark::rhs(0.0, y, ydot, sys.get()) == 0);
  c.y[l.density() + 17] = -0.1;
  BOOST_TEST(sphark::rhs(0.5, y, ydot, sys.get()) > 0);
  BOOST_TEST_REQUIRE(sys->failure().has_value());
  BOOST_TEST(sys->failure()->particle_id == 17);
  BOOST_TEST(sys->failure()->reason.find("density") != std::string::npos);
  c.y[l.density() + 17] = 1.0;
  c.y[l.energy() + 3] = -1e-3;
  BOOST_TEST(sphark::rhs(0.5, y, ydot, sys.get()) > 0);
  BOOST_TEST(sys->failure()->particle_id == 3);
  c.y[l.energy() + 3] = 1.0;
  c.y[l.velocity() + 5] = std::nan("");
  BOOST_TEST(sphark::rhs(0.5, y, ydot, sys.get()) > 0);
  BOOST_TEST(sys->failure()->particle_id == 2);  // component 5 of the velocity block belongs to particle 2
  N_VDestroy(y);
  N_VDestroy(ydot);
}

BOOST_AUTO_TEST_CASE(uniform_lattice_at_rest_stays_at_rest) {
  // Periodic uniform lattice, uniform state: every force cancels by symmetry (9), and ρ, E
  // do not change (7)–(8) since u_ij = 0. Round-off only.
  Cloud c = random_cloud(2, 20, 50, true);
  const StateLayout l{2, c.constants.mass.size(), 0};
  for (std::size_t i = 0; i < l.n; ++i) {
    c.y[l.position() + 2 * i] = (double(i % 20) + 0.5) / 20;
    c.y[l.position() + 2 * i + 1] = (double(i / 20) + 0.5) / 20;
    c.y[l.velocity() + 2 * i] = c.y[l.velocity() + 2 * i + 1] = 0.0;
    c.y[l.density() + i] = 1.0;
    c.y[l.energy() + i] = 2.5;
    c.constants.mass[i] = 1.0 / 400;
  }
  const auto f = evaluate(c);
  for (std::size_t i = 0; i < l.n; ++i) {
    BOOST_TEST(std::abs(f[l.velocity() + 2 * i]) < 1e-10);
    BOOST_TEST(f[l.density() + i] == 0.0);
    BOOST_TEST(f[l.energy() + i] == 0.0);
  }
}

BOOST_AUTO_TEST_SUITE_END()
