// sphark's N_Vector (integrate/vectors.hpp, src/integrate/state_vector.cpp) against SUNDIALS'
// serial vector: every element-wise operation bitwise equal to it (its special cases included),
// the fused and vector-array operations equal to SUNDIALS' generic forms over the standard ones,
// reductions equal to it for a vector of one block and within round-off of it for longer ones,
// and every result the same, bitwise, on 1 and 2 threads. Then the integrators on it: a run on 1
// and on 2 threads bitwise identical for rk2, ARKODE fixed and adaptive, and CVODE.
#include <boost/test/unit_test.hpp>
#include <nvector/nvector_serial.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "sphark/config.hpp"
#include "sphark/hydro/system.hpp"
#include "sphark/integrate/vectors.hpp"
#include "sphark/simulation.hpp"
#include "support.hpp"

using namespace sphark;

namespace {

struct Pair {
  N_Vector mine, serial;
};

// n random values in [−1, 1] (a few exact zeros and ±1 for the special cases), in both kinds.
std::vector<Pair> random_vectors(StateVectors& sv, std::size_t n, int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Pair> out;
  for (int k = 0; k < count; ++k) {
    N_Vector a = new_state_vector(sv.context(), n, sv.threads(), nullptr);
    N_Vector b = N_VNew_Serial(static_cast<sunindextype>(n), sv.context());
    for (std::size_t i = 0; i < n; ++i) {
      const double v = i % 97 == 0 ? 0.0 : u(rng);
      N_VGetArrayPointer(a)[i] = N_VGetArrayPointer(b)[i] = v;
    }
    out.push_back({a, b});
  }
  return out;
}

void destroy(std::vector<Pair>& vs) {
  for (auto& p : vs) {
    N_VDestroy(p.mine);
    N_VDestroy(p.serial);
  }
}

bool same(N_Vector a, N_Vector b) {
  return N_VGetLength(a) == N_VGetLength(b) &&
         std::memcmp(N_VGetArrayPointer(a), N_VGetArrayPointer(b), sizeof(double) * std::size_t(N_VGetLength(a))) == 0;
}

// Runs op on both kinds: `mine` on sphark's vectors, `serial` on the serial ones with the same
// data; the outputs (the vectors op wrote) must be bitwise equal.
void check_elementwise(StateVectors& sv, std::size_t n, const std::string& name,
                       const std::function<void(const std::vector<N_Vector>&)>& op) {
  auto v = random_vectors(sv, n, 4, 7);
  std::vector<N_Vector> mine, serial;
  for (auto& p : v) {
    mine.push_back(p.mine);
    serial.push_back(p.serial);
  }
  op(mine);
  op(serial);
  for (std::size_t k = 0; k < v.size(); ++k) BOOST_TEST(same(v[k].mine, v[k].serial), name << ": vector " << k << " differs (n = " << n << ")");
  destroy(v);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(vectors)

// Element-wise operations: bitwise the serial vector's, including its special cases (a = b, a = −b,
// ±1 coefficients, in-place forms), below and above the size at which operations go parallel.
BOOST_AUTO_TEST_CASE(elementwise_operations_equal_the_serial_vector) {
  for (int threads : {1, 2}) {
    StateVectors sv(threads);
    for (std::size_t n : {std::size_t{1000}, std::size_t{100003}}) {
      for (auto [a, b] : std::vector<std::pair<double, double>>{
               {0.7, -0.3}, {1.0, 0.4}, {0.4, 1.0}, {1.0, 1.0}, {1.0, -1.0}, {-1.0, 1.0}, {-1.0, 0.3}, {0.3, -1.0}, {0.6, 0.6}, {0.6, -0.6}}) {
        const std::string ab = " a=" + std::to_string(a) + " b=" + std::to_string(b);
        check_elementwise(sv, n, "linearsum" + ab, [=](const auto& v) { N_VLinearSum(a, v[0], b, v[1], v[2]); });
        check_elementwise(sv, n, "linearsum z=y" + ab, [=](const auto& v) { N_VLinearSum(a, v[0], b, v[1], v[1]); });
        check_elementwise(sv, n, "linearsum z=x" + ab, [=](const auto& v) { N_VLinearSum(a, v[0], b, v[1], v[0]); });
      }
      for (double c : {1.0, -1.0, 0.37})
        check_elementwise(sv, n, "scale " + std::to_string(c), [=](const auto& v) {
          N_VScale(c, v[0], v[1]);
          N_VScale(c, v[2], v[2]);
        });
      check_elementwise(sv, n, "const", [](const auto& v) { N_VConst(0.25, v[0]); });
      check_elementwise(sv, n, "prod", [](const auto& v) { N_VProd(v[0], v[1], v[2]); });
      check_elementwise(sv, n, "div", [](const auto& v) { N_VDiv(v[0], v[1], v[2]); });
      check_elementwise(sv, n, "abs", [](const auto& v) { N_VAbs(v[0], v[1]); });
      check_elementwise(sv, n, "inv", [](const auto& v) { N_VInv(v[0], v[1]); });
      check_elementwise(sv, n, "addconst", [](const auto& v) { N_VAddConst(v[0], 0.3, v[1]); });
      check_elementwise(sv, n, "compare", [](const auto& v) { N_VCompare(0.5, v[0], v[1]); });
      check_elementwise(sv, n, "invtest", [](const auto& v) {
        BOOST_TEST(N_VInvTest(v[0], v[1]) == SUNFALSE);  // the data hold zeros
      });
      check_elementwise(sv, n, "constrmask", [](const auto& v) {
        N_VScale(2.0, v[0], v[3]);  // constraints ±2, ±1.x, 0 in v[3]
        N_VConstrMask(v[3], v[1], v[2]);
      });
    }
  }
}

// Fused and vector-array operations equal SUNDIALS' generic forms over the standard operations
// (what the serial vector computes with its fused operations off, as sphark ran before): the
// serial vector is run here with them off.
BOOST_AUTO_TEST_CASE(fused_operations_equal_the_generic_forms) {
  for (int threads : {1, 2}) {
    StateVectors sv(threads);
    for (std::size_t n : {std::size_t{1000}, std::size_t{100003}}) {
      for (std::vector<double> c : std::vector<std::vector<double>>{{0.5}, {1.0, 0.3}, {0.6, 0.6}, {0.6, -0.6}, {1.0, 0.0, 0.7}, {0.2, -1.0, 1.0, 0.4}}) {
        const int nv = static_cast<int>(c.size());
        check_elementwise(sv, n, "linearcombination nvec=" + std::to_string(nv), [&](const auto& v) {
          N_Vector x[4] = {v[0], v[1], v[2], v[3]};
          BOOST_TEST(N_VLinearCombination(nv, c.data(), x, v[3]) == 0);
        });
        check_elementwise(sv, n, "linearcombination in place nvec=" + std::to_string(nv), [&](const auto& v) {
          N_Vector x[4] = {v[3], v[0], v[1], v[2]};
          BOOST_TEST(N_VLinearCombination(nv, c.data(), x, v[3]) == 0);
        });
        if (nv <= 3)
          check_elementwise(sv, n, "scaleaddmulti nvec=" + std::to_string(nv), [&](const auto& v) {
            N_Vector y[3] = {v[1], v[2], v[3]};
            BOOST_TEST(N_VScaleAddMulti(nv, c.data(), v[0], y, y) == 0);
          });
      }
      check_elementwise(sv, n, "linearsumvectorarray", [](const auto& v) {
        N_Vector x[2] = {v[0], v[1]}, z[2] = {v[2], v[3]};
        BOOST_TEST(N_VLinearSumVectorArray(2, 0.6, x, 0.6, x, z) == 0);
      });
      check_elementwise(sv, n, "scalevectorarray", [](const auto& v) {
        double c[2] = {1.0, 0.3};
        N_Vector x[2] = {v[0], v[1]}, z[2] = {v[2], v[3]};
        BOOST_TEST(N_VScaleVectorArray(2, c, x, z) == 0);
      });
    }
  }
}

// Reductions: the sums (eight lanes per block, the block sums in order) differ from the serial
// vector's single running sum by round-off only: each of two sums of n terms is within
// (n − 1) ε Σ|terms| of the exact one, so they differ by at most 2 n ε Σ|terms| (a bound, not a
// fit: measured 6e-17 Σ|terms| for the dot product, whose terms cancel; a lost or doubled block
// or lane is off by ~1e-3 Σ|terms| or more); minima and maxima exactly; and 1 and 2 threads
// bitwise equal.
BOOST_AUTO_TEST_CASE(reductions_are_the_serial_ones_and_do_not_depend_on_threads) {
  for (std::size_t n : {std::size_t{13}, std::size_t{20003}, std::size_t{300007}}) {
    std::vector<double> results[2];
    for (int threads : {1, 2}) {
      StateVectors sv(threads);
      auto v = random_vectors(sv, n, 3, 11);
      N_VAbs(v[2].mine, v[2].mine);
      N_VAbs(v[2].serial, v[2].serial);  // weights ≥ 0
      const double eps = std::numeric_limits<double>::epsilon();
      // The sum of |terms| of Σ x_i y_i (a serial-vector dot product of |x| and |y|).
      auto abs_dot = [&](N_Vector x, N_Vector y) {
        N_Vector ax = N_VClone(x), ay = N_VClone(y);
        N_VAbs(x, ax);
        N_VAbs(y, ay);
        const double d = N_VDotProd(ax, ay);
        N_VDestroy(ax);
        N_VDestroy(ay);
        return d;
      };
      // sum_of_abs: Σ|terms| of the sum behind the result (the result itself for a sum of squares
      // or of |x|; 0 for minima and maxima: exact); `root`: the result is its square root, half
      // the relative error.
      auto both = [&](auto f, const char* name, double sum_of_abs, bool root) {
        const double a = f(v[0].mine, v[1].mine, v[2].mine), b = f(v[0].serial, v[1].serial, v[2].serial);
        results[threads - 1].push_back(a);
        const double bound = 2.0 * double(n) * eps * (root ? 0.5 * b : sum_of_abs);
        if (sum_of_abs == 0.0) BOOST_TEST(a == b, name << " n=" << n << ": " << a << " vs serial " << b);
        else BOOST_TEST(std::abs(a - b) <= bound, name << " n=" << n << ": " << a << " vs serial " << b);
      };
      const double l1 = N_VL1Norm(v[0].serial);
      both([](N_Vector x, N_Vector y, N_Vector) { return N_VDotProd(x, y); }, "dotprod", abs_dot(v[0].serial, v[1].serial), false);
      both([](N_Vector x, N_Vector, N_Vector w) { return N_VWrmsNorm(x, w); }, "wrmsnorm", 1.0, true);
      both([](N_Vector x, N_Vector y, N_Vector w) { return N_VWrmsNormMask(x, w, y); }, "wrmsnormmask", 1.0, true);
      both([](N_Vector x, N_Vector, N_Vector w) { return N_VWL2Norm(x, w); }, "wl2norm", 1.0, true);
      both([](N_Vector x, N_Vector, N_Vector) { return N_VL1Norm(x); }, "l1norm", l1, false);
      both([](N_Vector x, N_Vector, N_Vector) { return N_VMaxNorm(x); }, "maxnorm", 0.0, false);
      both([](N_Vector x, N_Vector, N_Vector) { return N_VMin(x); }, "min", 0.0, false);
      both([](N_Vector x, N_Vector y, N_Vector) { return N_VMinQuotient(x, y); }, "minquotient", 0.0, false);
      double mine[2], serial[2];
      N_Vector ym[2] = {v[1].mine, v[2].mine}, ys[2] = {v[1].serial, v[2].serial};
      N_VDotProdMulti(2, v[0].mine, ym, mine);
      N_VDotProdMulti(2, v[0].serial, ys, serial);
      for (int k = 0; k < 2; ++k) {
        BOOST_TEST(mine[k] == N_VDotProd(v[0].mine, ym[k]));
        const double bound = 2.0 * double(n) * eps * abs_dot(v[0].serial, ys[k]);
        BOOST_TEST(std::abs(mine[k] - serial[k]) <= bound);
      }
      destroy(v);
    }
    BOOST_TEST(results[0] == results[1], "n=" << n << ": a reduction differs between 1 and 2 threads");
  }
}

// The integrators on these vectors: a 2D run long enough to go parallel (6000 particles: 36 000
// values, two reduction blocks) gives bitwise the same state on 1 and 2 threads with rk2, ARKODE
// fixed midpoint and adaptive Bogacki–Shampine, and CVODE Adams.
BOOST_AUTO_TEST_CASE(integrators_are_bitwise_the_same_on_one_and_two_threads) {
  const std::string path = testing::source_path("cases/shock_tube_2d.toml");
  const std::vector<std::vector<std::string>> settings = {
      {"integrator.method=rk2"},
      {"integrator.method=arkode", "integrator.mode=fixed"},
      {"integrator.method=arkode", "integrator.mode=adaptive", "integrator.table=ARKODE_BOGACKI_SHAMPINE_4_2_3"},
      {"integrator.method=cvode"}};
  for (const auto& s : settings) {
    std::vector<std::string> sets = {"particles.count=6000", "output.times=[0.02]"};
    sets.insert(sets.end(), s.begin(), s.end());
    const Scene scene = load_scene(path, sets);
    std::vector<double> states[2];
    long steps[2];
    for (int threads : {1, 2}) {
      Simulation sim(scene, threads);
      sim.advance_to(scene.end_time());
      states[threads - 1].assign(sim.state().begin(), sim.state().end());
      steps[threads - 1] = sim.step();
    }
    BOOST_TEST(steps[0] == steps[1], s.back());
    BOOST_TEST(states[0].size() * sizeof(double) > 32768u * 8u);
    BOOST_TEST(std::memcmp(states[0].data(), states[1].data(), states[0].size() * sizeof(double)) == 0,
               s.back() << ": 1 and 2 threads differ");
  }
}

// Deferred operations (src/integrate/state_vector.cpp): the element-wise operations of a vector
// and its clones are queued and run chunk by chunk when a value is read. A CVODE-like sequence
// on clones — the predictor's nested linear sums, scaling, constants, linear combinations,
// ScaleAddMulti, more operations than the queue holds, a norm in between, an operation with a
// vector of another family, a vector destroyed while queued operations still read and write it,
// a new data pointer — gives bitwise the serial vector's values, on 1 and 2 threads, for a
// length below a chunk and one above the parallel threshold that is no multiple of a chunk, and
// with every build of the operations (baseline, AVX2, AVX-512: SPHARK_KERNEL chooses, as for the
// pair loops; a build this CPU lacks is skipped and named).
BOOST_AUTO_TEST_CASE(deferred_operations_and_every_build_equal_the_serial_vector) {
  const std::string best = hydro::pair_loop_isa();
  std::vector<const char*> builds = {"baseline"};
  if (best != "baseline") builds.push_back("avx2");
  else BOOST_TEST_MESSAGE("no AVX2 on this CPU: its build is not tested");
  if (best == "avx512") builds.push_back("avx512");
  else BOOST_TEST_MESSAGE("no AVX-512 on this CPU: its build is not tested");
  // The sequence on one kind of vector: `family` makes a vector of the first's family (a clone),
  // `other` one of another family; returns the values of the surviving vectors and the norms.
  auto sequence = [](N_Vector first, const std::function<N_Vector()>& other, std::vector<double>& norms) {
    const std::size_t n = std::size_t(N_VGetLength(first));
    std::vector<N_Vector> z = {first};
    for (int k = 1; k < 7; ++k) z.push_back(N_VClone(first));
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (N_Vector v : z)
      for (std::size_t i = 0; i < n; ++i) N_VGetArrayPointer(v)[i] = u(rng);
    for (int step = 0; step < 3; ++step) {
      for (int k = 1; k <= 4; ++k)  // cvPredict at q = 4: 10 linear sums in place
        for (int j = 4; j >= k; --j) N_VLinearSum(1.0, z[j - 1], 1.0, z[j], z[j - 1]);
      N_VConst(0.0, z[5]);
      N_VLinearSum(0.25, z[1], -1.0, z[0], z[5]);
      N_VScale(0.5, z[5], z[5]);
      N_VScale(1.0, z[5], z[6]);
      double l[5] = {1.0, 0.5, 0.25, 0.125, 0.0625};
      N_VScaleAddMulti(5, l, z[6], z.data(), z.data());
      double c[3] = {0.3, -0.7, 1.1};
      N_Vector X[3] = {z[0], z[2], z[3]};
      N_VLinearCombination(3, c, X, z[4]);
      N_VProd(z[1], z[2], z[6]);
      N_VAbs(z[6], z[6]);
      N_VAddConst(z[6], 1.0, z[6]);
      N_VInv(z[6], z[6]);
      for (int k = 0; k < 60; ++k) N_VLinearSum(1.0, z[6], 1e-3, z[1], z[6]);  // more than the queue holds
      norms.push_back(N_VWrmsNorm(z[1], z[6]));
      N_Vector o = other();  // another family: its operation runs at once, after the queue
      N_VScale(2.0, z[3], o);
      N_VLinearSum(1.0, o, -1.0, z[4], z[4]);
      N_VDestroy(o);
    }
    N_VLinearSum(1.0, z[5], 1.0, z[2], z[1]);
    N_VScale(3.0, z[5], z[0]);
    N_VDestroy(z[5]);  // queued operations read it: they run first
    z.erase(z.begin() + 5);
    std::vector<double> own(n), values;
    N_VScale(-1.0, z[0], z[2]);
    double* allocated = N_VGetArrayPointer(z[3]);
    N_VSetArrayPointer(own.data(), z[3]);  // queued ones write the old array: they run first
    N_VConst(4.0, z[3]);
    for (N_Vector v : z) values.insert(values.end(), N_VGetArrayPointer(v), N_VGetArrayPointer(v) + n);
    N_VSetArrayPointer(allocated, z[3]);  // the vector's own array again, which N_VDestroy frees
    for (std::size_t k = 1; k < z.size(); ++k) N_VDestroy(z[k]);
    return values;
  };
  for (std::size_t n : {std::size_t{1000}, std::size_t{100003}}) {
    SUNContext ctx = nullptr;
    BOOST_REQUIRE(SUNContext_Create(nullptr, &ctx) == 0);
    std::vector<double> serial_norms;
    N_Vector s0 = N_VNew_Serial(sunindextype(n), ctx);
    const auto serial = sequence(s0, [&] { return N_VNew_Serial(sunindextype(n), ctx); }, serial_norms);
    N_VDestroy(s0);
    for (const char* build : builds)
      for (int threads : {1, 2}) {
        setenv("SPHARK_KERNEL", build, 1);
        std::vector<double> norms;
        N_Vector m0 = new_state_vector(ctx, n, threads, nullptr);
        const auto mine = sequence(m0, [&] { return new_state_vector(ctx, n, threads, nullptr); }, norms);
        N_VDestroy(m0);
        unsetenv("SPHARK_KERNEL");
        BOOST_TEST(mine.size() == serial.size());
        BOOST_TEST(std::memcmp(mine.data(), serial.data(), sizeof(double) * serial.size()) == 0,
                   build << ", " << threads << " threads, n = " << n << ": values differ from the serial vector's");
        // A norm sums in blocks: its sum of n squares within 2 n ε of the serial one's (the
        // reductions' test), the square root within n ε relative.
        const double bound = static_cast<double>(n) * std::numeric_limits<double>::epsilon();
        for (std::size_t k = 0; k < norms.size(); ++k)
          BOOST_TEST(std::abs(norms[k] - serial_norms[k]) <= bound * serial_norms[k], build << ": norm " << k);
      }
    SUNContext_Free(&ctx);
  }
}

BOOST_AUTO_TEST_SUITE_END()
