// sphark's N_Vector (include/sphark/integrate/vectors.hpp): the state's vector operations on the
// Rhs's threads, deterministic.
//
// * Element-wise operations compute, element by element, the expressions of SUNDIALS' serial
//   vector (its special cases included: a = b gives c(x + y), not a x + b y): results are bitwise
//   those of NVECTOR_SERIAL, for any thread count.
// * Reductions (dot products, norms, sums) sum fixed blocks of `block` values, then the block
//   sums in block order: the same result for any thread count. Within a block, value i goes to
//   lane i mod 8 of eight running sums, combined as ((l0+l1)+(l2+l3))+((l4+l5)+(l6+l7)): the
//   loop vectorises (a single running sum is a chain of dependent additions, 2-3x slower than a
//   linear sum over the same data). The sums differ from the serial vector's single running sum
//   by round-off (bounded in tests/test_vectors.cpp).
// * Minima and maxima are order-free.
// * The fused and vector-array operations are implemented (one pass over memory per stage
//   instead of one per term), with the arithmetic of SUNDIALS' generic forms over the standard
//   operations (what the serial vector, whose fused operations are off by default, computed).
// * The local reductions (…local) are those an MPI vector built on this one (N_VMake_MPIPlusX)
//   combines across ranks.
// * Element-wise operations are deferred: those of one family (a vector made here and its
//   clones: all of an integrator's vectors, which SUNDIALS clones from the state) are queued and
//   run together, chunk by chunk of `chunk` values, when a value is needed — a reduction, the
//   data pointer (the Rhs), a vector of another family, destruction, a new array. CVODE's predictor alone
//   is q(q+1)/2 linear sums over the Nordsieck array per step; run one by one they stream it
//   from memory q(q+1)/2 times, queued once. Each element still gets the same operations in
//   the same order: the results are bitwise those of running them one by one.
// * The operations are compiled three times (state_vector_ops.hpp): baseline, AVX2 and
//   AVX-512, bitwise the same results; a vector gets the best build the CPU has, the one the
//   pair loops use (SPHARK_KERNEL=baseline|avx2|avx512 asks for one).
// Each operation adds its wall time to the vectors' VectorTimes (`sphark run -v`).
#include <sundials/sundials_nvector.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

#include "sphark/hydro/system.hpp"
#include "sphark/integrate/vectors.hpp"
#include "state_vector_core.hpp"

namespace sphark {
namespace state_vector {

void run_pending(Pending& p) {
  if (p.count == 0) return;
  const std::size_t m = p.count, n = p.length;
  VectorTimes* times = p.times;
  const bool timed = times && times->depth == 0;  // else an enclosing operation times it
  const Clock::time_point t0 = timed ? Clock::now() : Clock::time_point{};
  p.count = 0;
  auto range = [&p, m](std::size_t b, std::size_t e) {
    for (std::size_t s = b; s < e; s += chunk) {
      const std::size_t t = std::min(e, s + chunk);
      for (std::size_t k = 0; k < m; ++k) p.ops[k].run(p.ops[k].f, s, t);
    }
  };
  const int nt = n < min_parallel ? 1 : p.threads;
  if (nt <= 1) {
    range(0, n);
  } else {
#pragma omp parallel num_threads(nt)
    {
      const std::size_t t = static_cast<std::size_t>(omp_get_thread_num()), T = static_cast<std::size_t>(omp_get_num_threads());
      range(n * t / T, n * (t + 1) / T);
    }
  }
  if (timed) times->seconds += std::chrono::duration<double>(Clock::now() - t0).count();
}

N_Vector_ID get_id(N_Vector) { return SUNDIALS_NVEC_CUSTOM; }

N_Vector clone(N_Vector w) {
  N_Vector v = clone_empty(w);
  if (!v) return nullptr;
  Content* c = C(v);
  if (c->length > 0) {
    c->data = static_cast<double*>(std::malloc(c->length * sizeof(double)));
    if (!c->data) {
      N_VDestroy(v);
      return nullptr;
    }
    c->own = true;
  }
  return v;
}

void destroy(N_Vector v) {
  if (!v) return;
  if (Content* c = C(v)) {
    settle(v);  // queued operations may read or write it
    if (c->own) std::free(c->data);
    delete c;
    v->content = nullptr;
  }
  N_VFreeEmpty(v);
}

void space(N_Vector v, sunindextype* lrw, sunindextype* liw) {
  *lrw = static_cast<sunindextype>(N(v));
  *liw = 1;
}

double* get_data(N_Vector v) { return D(v); }
void set_data(double* data, N_Vector v) {
  settle(v);
  C(v)->data = data;
}
void* get_communicator(N_Vector) { return nullptr; }
sunindextype get_length(N_Vector v) { return static_cast<sunindextype>(N(v)); }

}  // namespace state_vector

namespace {

using namespace state_vector;

// The operations of the pair loops' instruction set (hydro::pair_loop_isa: the best the CPU
// has, or SPHARK_KERNEL's; a bad SPHARK_KERNEL is reported by the pair loop: baseline here).
// Returns that build's error weights.
auto attach_best(N_Vector_Ops o) -> bool (*)(N_Vector, double, double, N_Vector) {
  std::string isa = "baseline";
  try {
    isa = hydro::pair_loop_isa();
  } catch (const std::invalid_argument&) {
  }
  if (isa == "avx512") {
    avx512::attach(o);
    return avx512::weights;
  }
  if (isa == "avx2") {
    avx2::attach(o);
    return avx2::weights;
  }
  baseline::attach(o);
  return baseline::weights;
}

N_Vector make_vector(SUNContext ctx, std::size_t n, bool allocate, int threads, std::shared_ptr<VectorTimes> times) {
  N_Vector v = N_VNewEmpty(ctx);
  if (!v) return nullptr;
  const auto weights = attach_best(v->ops);
  auto* c = new (std::nothrow) Content;
  if (!c) {
    N_VFreeEmpty(v);
    return nullptr;
  }
  c->length = n;
  c->threads = threads;
  c->times = std::move(times);
  c->weights = weights;
  v->content = c;
  try {
    c->pending = std::make_shared<Pending>();
  } catch (const std::bad_alloc&) {
    destroy(v);
    return nullptr;
  }
  c->pending->length = n;
  c->pending->times = c->times.get();
  if (allocate && n > 0) {
    c->data = static_cast<double*>(std::malloc(n * sizeof(double)));
    if (!c->data) {
      destroy(v);
      return nullptr;
    }
    c->own = true;
  }
  return v;
}

}  // namespace

N_Vector state_vector::clone_empty(N_Vector w) {
  if (!w) return nullptr;
  N_Vector v = N_VNewEmpty(w->sunctx);
  if (!v) return nullptr;
  if (N_VCopyOps(w, v) != 0) {
    N_VFreeEmpty(v);
    return nullptr;
  }
  auto* c = new (std::nothrow) Content;
  if (!c) {
    N_VFreeEmpty(v);
    return nullptr;
  }
  c->length = N(w);
  c->threads = C(w)->threads;
  c->times = C(w)->times;
  c->pending = C(w)->pending;
  c->weights = C(w)->weights;
  v->content = c;
  return v;
}

N_Vector new_state_vector(SUNContext ctx, std::size_t length, int threads, std::shared_ptr<VectorTimes> times) {
  return make_vector(ctx, length, true, threads, std::move(times));
}

bool is_state_vector(N_Vector v) { return v && v->ops && v->ops->nvgetvectorid == get_id; }

bool error_weights(N_Vector y_given, double rtol, double atol, N_Vector w_given) {
  // An MPIPlusX vector's weights are its local vector's (on its threads, this rank's values).
  N_Vector y = local_vector(y_given), w = local_vector(w_given);
  if (is_state_vector(y) && is_state_vector(w)) return C(w)->weights(y, rtol, atol, w);
  // Any other vector: the same operations, rounded as SUNDIALS' sequence rounds them.
  const std::size_t n = local_length(y);
  const double* yd = N_VGetArrayPointer(y);
  double* wd = N_VGetArrayPointer(w);
  if (atol <= 0.0)
    for (std::size_t i = 0; i < n; ++i)
      if (!(rtol * std::abs(yd[i]) + atol > 0.0)) return false;
  for (std::size_t i = 0; i < n; ++i) wd[i] = 1.0 / (rtol * std::abs(yd[i]) + atol);
  return true;
}

void set_state_vector_threads(N_Vector v, int threads) {
  if (is_state_vector(v)) C(v)->threads = threads;
}

}  // namespace sphark
