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
// Each operation adds its wall time to the vectors' VectorTimes (`sphark run -v`).
#include <sundials/sundials_nvector.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>
#include <type_traits>
#include <vector>

#include "sphark/integrate/vectors.hpp"

namespace sphark {
namespace {

using Clock = std::chrono::steady_clock;

// Values per reduction block, and below which an operation stays on one thread (a parallel
// region costs microseconds; at ~30000 particles two serial linear sums of an rk2 step were 7%
// of a two-thread run).
constexpr std::size_t block = std::size_t{1} << 15;
constexpr std::size_t min_parallel = std::size_t{1} << 15;

struct Content {
  std::size_t length = 0;
  double* data = nullptr;
  bool own = false;
  int threads = 0;
  std::shared_ptr<VectorTimes> times;
  std::vector<double> partial;  // block sums (scratch, reused)
};

Content* C(N_Vector v) { return static_cast<Content*>(v->content); }
double* D(N_Vector v) { return C(v)->data; }
std::size_t N(N_Vector v) { return C(v)->length; }

int threads_for(N_Vector v) {
  const std::size_t n = N(v);
  if (n < min_parallel) return 1;
  const int t = C(v)->threads;
  return t > 0 ? t : omp_get_max_threads();
}

// Times one operation (the outermost: an operation calling another is not counted twice).
class Timed {
 public:
  explicit Timed(N_Vector v) : times_(C(v)->times.get()) {
    if (times_ && times_->depth++ == 0) t0_ = Clock::now();
  }
  ~Timed() {
    if (times_ && --times_->depth == 0) {
      times_->seconds += std::chrono::duration<double>(Clock::now() - t0_).count();
      ++times_->calls;
    }
  }
  Timed(const Timed&) = delete;
  Timed& operator=(const Timed&) = delete;

 private:
  VectorTimes* times_;
  Clock::time_point t0_{};
};

// z[i] = f(i) for every i, on the vector's threads.
template <class F>
void each(N_Vector v, F f) {
  const std::size_t n = N(v);
  const int nt = threads_for(v);
  if (nt == 1) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
#pragma omp parallel for simd num_threads(nt) schedule(static)
  for (std::size_t i = 0; i < n; ++i) f(i);
}

// Σ_{i in [b, e)} term(i) in eight lanes (see the top); b is a multiple of 8.
template <class F>
double block_sum(std::size_t b, std::size_t e, F term) {
  double l[8] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  std::size_t i = b;
  for (; i + 8 <= e; i += 8) {
#pragma omp simd
    for (int k = 0; k < 8; ++k) l[k] += term(i + std::size_t(k));
  }
  for (int k = 0; i < e; ++i, ++k) l[k] += term(i);
  return ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]));
}

// Σ_i term(i) in fixed blocks (see the top).
template <class F>
double sum(N_Vector v, F term) {
  static_assert(block % 8 == 0);
  const std::size_t n = N(v);
  const std::size_t nb = n == 0 ? 0 : (n + block - 1) / block;
  if (nb <= 1) return block_sum(0, n, term);
  std::vector<double>& partial = C(v)->partial;
  partial.assign(nb, 0.0);
  const int nt = threads_for(v);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (std::size_t b = 0; b < nb; ++b) {
    partial[b] = block_sum(b * block, std::min(n, (b + 1) * block), term);
  }
  double s = 0.0;
  for (double p : partial) s += p;
  return s;
}

// The first value of `better` over all i (an order-free reduction of min/max kind), starting
// from init.
template <class F, class Better>
double extreme(N_Vector v, double init, F value, Better better) {
  const std::size_t n = N(v);
  const int nt = threads_for(v);
  if (nt == 1) {
    double m = init;
    for (std::size_t i = 0; i < n; ++i)
      if (better(value(i), m)) m = value(i);
    return m;
  }
  std::vector<double> part(static_cast<std::size_t>(nt), init);
#pragma omp parallel num_threads(nt)
  {
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t i0 = n * t / std::size_t(nt), i1 = n * (t + 1) / std::size_t(nt);
    double m = init;
    for (std::size_t i = i0; i < i1; ++i)
      if (better(value(i), m)) m = value(i);
    part[t] = m;
  }
  double m = init;
  for (double p : part)
    if (better(p, m)) m = p;
  return m;
}

// ---- constructors and utilities ----------------------------------------------------------

N_Vector_ID get_id(N_Vector) { return SUNDIALS_NVEC_CUSTOM; }

N_Vector clone_empty(N_Vector w);

N_Vector make_vector(SUNContext ctx, std::size_t n, bool allocate, int threads, std::shared_ptr<VectorTimes> times);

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
void set_data(double* data, N_Vector v) { C(v)->data = data; }
void* get_communicator(N_Vector) { return nullptr; }
sunindextype get_length(N_Vector v) { return static_cast<sunindextype>(N(v)); }

// ---- element-wise operations (the serial vector's expressions) ---------------------------

void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
  Timed timed(z);
  const double *xd = D(x), *yd = D(y);
  double* zd = D(z);
  if (b == 1.0 && z == y) return each(z, [=](std::size_t i) { zd[i] = a * xd[i] + zd[i]; });  // y <- a x + y
  if (a == 1.0 && z == x) return each(z, [=](std::size_t i) { zd[i] = b * yd[i] + zd[i]; });  // x <- b y + x
  if (a == 1.0 && b == 1.0) return each(z, [=](std::size_t i) { zd[i] = xd[i] + yd[i]; });
  if (a == 1.0 && b == -1.0) return each(z, [=](std::size_t i) { zd[i] = xd[i] - yd[i]; });
  if (a == -1.0 && b == 1.0) return each(z, [=](std::size_t i) { zd[i] = yd[i] - xd[i]; });
  if (a == 1.0) return each(z, [=](std::size_t i) { zd[i] = b * yd[i] + xd[i]; });
  if (b == 1.0) return each(z, [=](std::size_t i) { zd[i] = a * xd[i] + yd[i]; });
  if (a == -1.0) return each(z, [=](std::size_t i) { zd[i] = b * yd[i] - xd[i]; });
  if (b == -1.0) return each(z, [=](std::size_t i) { zd[i] = a * xd[i] - yd[i]; });
  if (a == b) return each(z, [=](std::size_t i) { zd[i] = a * (xd[i] + yd[i]); });
  if (a == -b) return each(z, [=](std::size_t i) { zd[i] = a * (xd[i] - yd[i]); });
  each(z, [=](std::size_t i) { zd[i] = (a * xd[i]) + (b * yd[i]); });
}

void constant(double c, N_Vector z) {
  Timed timed(z);
  double* zd = D(z);
  each(z, [=](std::size_t i) { zd[i] = c; });
}

void prod(N_Vector x, N_Vector y, N_Vector z) {
  Timed timed(z);
  const double *xd = D(x), *yd = D(y);
  double* zd = D(z);
  each(z, [=](std::size_t i) { zd[i] = xd[i] * yd[i]; });
}

void div(N_Vector x, N_Vector y, N_Vector z) {
  Timed timed(z);
  const double *xd = D(x), *yd = D(y);
  double* zd = D(z);
  each(z, [=](std::size_t i) { zd[i] = xd[i] / yd[i]; });
}

void scale(double c, N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = D(x);
  double* zd = D(z);
  if (z == x) return each(z, [=](std::size_t i) { zd[i] = c * zd[i]; });
  if (c == 1.0) return each(z, [=](std::size_t i) { zd[i] = xd[i]; });
  if (c == -1.0) return each(z, [=](std::size_t i) { zd[i] = -xd[i]; });
  each(z, [=](std::size_t i) { zd[i] = c * xd[i]; });
}

void abs(N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = D(x);
  double* zd = D(z);
  each(z, [=](std::size_t i) { zd[i] = std::abs(xd[i]); });
}

void inv(N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = D(x);
  double* zd = D(z);
  each(z, [=](std::size_t i) { zd[i] = 1.0 / xd[i]; });
}

void add_const(N_Vector x, double b, N_Vector z) {
  Timed timed(z);
  const double* xd = D(x);
  double* zd = D(z);
  each(z, [=](std::size_t i) { zd[i] = xd[i] + b; });
}

void compare(double c, N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = D(x);
  double* zd = D(z);
  each(z, [=](std::size_t i) { zd[i] = std::abs(xd[i]) >= c ? 1.0 : 0.0; });
}

// ---- reductions ----------------------------------------------------------------------------

double dot(N_Vector x, N_Vector y) {
  Timed timed(x);
  const double *xd = D(x), *yd = D(y);
  return sum(x, [=](std::size_t i) { return xd[i] * yd[i]; });
}

// max |x_i| in eight lanes per thread (|x| ≥ 0 has one zero, and a comparison never selects a
// NaN, as in the serial vector): exactly the serial vector's value, but vectorised.
double max_norm(N_Vector x) {
  Timed timed(x);
  const double* xd = D(x);
  const std::size_t n = N(x);
  const int nt = threads_for(x);
  std::vector<double> part(static_cast<std::size_t>(nt), 0.0);
#pragma omp parallel num_threads(nt)
  {
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t i0 = n * t / std::size_t(nt) / 8 * 8, i1 = t + 1 == std::size_t(nt) ? n : n * (t + 1) / std::size_t(nt) / 8 * 8;
    double l[8] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    std::size_t i = i0;
    for (; i + 8 <= i1; i += 8) {
#pragma omp simd
      for (int k = 0; k < 8; ++k) {
        const double a = std::abs(xd[i + std::size_t(k)]);
        l[k] = a > l[k] ? a : l[k];
      }
    }
    double m = 0.0;
    for (; i < i1; ++i) m = std::abs(xd[i]) > m ? std::abs(xd[i]) : m;
    for (double v : l) m = v > m ? v : m;
    part[t] = m;
  }
  double m = 0.0;
  for (double p : part) m = p > m ? p : m;
  return m;
}

double wsqrsum(N_Vector x, N_Vector w) {
  Timed timed(x);
  const double *xd = D(x), *wd = D(w);
  return sum(x, [=](std::size_t i) {
    const double p = xd[i] * wd[i];
    return p * p;
  });
}

double wsqrsum_mask(N_Vector x, N_Vector w, N_Vector id) {
  Timed timed(x);
  const double *xd = D(x), *wd = D(w), *idd = D(id);
  return sum(x, [=](std::size_t i) {
    const double p = xd[i] * wd[i];
    return idd[i] > 0.0 ? p * p : 0.0;
  });
}

double wrms_norm(N_Vector x, N_Vector w) {
  Timed timed(x);
  return std::sqrt(wsqrsum(x, w) / static_cast<double>(N(x)));
}

double wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  Timed timed(x);
  return std::sqrt(wsqrsum_mask(x, w, id) / static_cast<double>(N(x)));
}

double min_value(N_Vector x) {
  Timed timed(x);
  const double* xd = D(x);
  if (N(x) == 0) return std::numeric_limits<double>::max();
  return extreme(x, xd[0], [=](std::size_t i) { return xd[i]; }, [](double a, double b) { return a < b; });
}

double wl2_norm(N_Vector x, N_Vector w) {
  Timed timed(x);
  return std::sqrt(wsqrsum(x, w));
}

double l1_norm(N_Vector x) {
  Timed timed(x);
  const double* xd = D(x);
  return sum(x, [=](std::size_t i) { return std::abs(xd[i]); });
}

booleantype inv_test(N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = D(x);
  double* zd = D(z);
  const double zeros = sum(x, [=](std::size_t i) {
    if (xd[i] == 0.0) return 1.0;
    zd[i] = 1.0 / xd[i];
    return 0.0;
  });
  return zeros == 0.0 ? SUNTRUE : SUNFALSE;
}

booleantype constr_mask(N_Vector c, N_Vector x, N_Vector m) {
  Timed timed(m);
  const double *cd = D(c), *xd = D(x);
  double* md = D(m);
  const double violated = sum(m, [=](std::size_t i) {
    md[i] = 0.0;
    if (cd[i] == 0.0) return 0.0;
    const bool v = (std::abs(cd[i]) > 1.5 && xd[i] * cd[i] <= 0.0) || (std::abs(cd[i]) > 0.5 && xd[i] * cd[i] < 0.0);
    if (!v) return 0.0;
    md[i] = 1.0;
    return 1.0;
  });
  return violated == 0.0 ? SUNTRUE : SUNFALSE;
}

double min_quotient(N_Vector num, N_Vector denom) {
  Timed timed(num);
  const double *nd = D(num), *dd = D(denom);
  const double big = std::numeric_limits<double>::max();
  return extreme(num, big, [=](std::size_t i) { return dd[i] == 0.0 ? big : nd[i] / dd[i]; },
                 [](double a, double b) { return a < b; });
}

// ---- fused and vector-array operations -----------------------------------------------------

// z = Σ c_k X_k, per element c_0 x_0 then + c_k x_k in k order: the arithmetic of SUNDIALS'
// generic N_VLinearCombination over N_VScale and N_VLinearSum, which the serial vector (fused
// operations off by default) ran before this vector: fixed-step ARKODE results are bitwise
// theirs. (The serial vector's own fused form differs for two vectors with c_0 = ±c_1.)
int linear_combination(int nvec, double* c, N_Vector* X, N_Vector z) {
  if (nvec < 1) return -1;
  Timed timed(z);
  // z among X_1.. (not X_0): the generic form reads the partial sum there; do exactly that.
  for (int k = 1; k < nvec; ++k)
    if (X[k] == z) {
      scale(c[0], X[0], z);
      for (int j = 1; j < nvec; ++j) linear_sum(c[j], X[j], 1.0, z, z);
      return 0;
    }
  // Passes of up to four terms (per element the same sums in the same order): the loops
  // vectorise, which a loop over a run-time number of vectors inside the element loop does not.
  double* zd = D(z);
  int k = 0;
  while (k < nvec) {
    const bool first = k == 0;
    const int m = std::min(4, nvec - k);
    const double* x0 = D(X[k]);
    const double* x1 = m > 1 ? D(X[k + 1]) : nullptr;
    const double* x2 = m > 2 ? D(X[k + 2]) : nullptr;
    const double* x3 = m > 3 ? D(X[k + 3]) : nullptr;
    const double c0 = c[k], c1 = m > 1 ? c[k + 1] : 0.0, c2 = m > 2 ? c[k + 2] : 0.0, c3 = m > 3 ? c[k + 3] : 0.0;
    auto pass = [&](auto terms, auto from_z) {
      constexpr int M = decltype(terms)::value;
      constexpr bool Z = decltype(from_z)::value;
      each(z, [=](std::size_t i) {
        double s = Z ? c0 * x0[i] + zd[i] : c0 * x0[i];
        if constexpr (M > 1) s = c1 * x1[i] + s;
        if constexpr (M > 2) s = c2 * x2[i] + s;
        if constexpr (M > 3) s = c3 * x3[i] + s;
        zd[i] = s;
      });
    };
    using std::integral_constant;
    auto run = [&](auto from_z) {
      switch (m) {
        case 1: return pass(integral_constant<int, 1>{}, from_z);
        case 2: return pass(integral_constant<int, 2>{}, from_z);
        case 3: return pass(integral_constant<int, 3>{}, from_z);
        default: return pass(integral_constant<int, 4>{}, from_z);
      }
    };
    if (first) run(std::false_type{});
    else run(std::true_type{});
    k += m;
  }
  return 0;
}

// Z_k = a_k x + Y_k (the generic form over N_VLinearSum, whose special cases give the same
// values here).
int scale_add_multi(int nvec, double* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  if (nvec < 1) return -1;
  Timed timed(x);
  const double* xd = D(x);
  for (int k = 0; k < nvec; ++k) {
    const double* yd = D(Y[k]);
    double* zd = D(Z[k]);
    const double ak = a[k];
    each(x, [=](std::size_t i) { zd[i] = ak * xd[i] + yd[i]; });
  }
  return 0;
}

int dot_prod_multi(int nvec, N_Vector x, N_Vector* Y, double* dots) {
  if (nvec < 1) return -1;
  Timed timed(x);
  for (int k = 0; k < nvec; ++k) dots[k] = dot(x, Y[k]);
  return 0;
}

int linear_sum_vector_array(int nvec, double a, N_Vector* X, double b, N_Vector* Y, N_Vector* Z) {
  if (nvec < 1) return -1;
  Timed timed(Z[0]);
  for (int k = 0; k < nvec; ++k) linear_sum(a, X[k], b, Y[k], Z[k]);
  return 0;
}

int scale_vector_array(int nvec, double* c, N_Vector* X, N_Vector* Z) {
  if (nvec < 1) return -1;
  Timed timed(Z[0]);
  for (int k = 0; k < nvec; ++k) scale(c[k], X[k], Z[k]);
  return 0;
}

int const_vector_array(int nvec, double c, N_Vector* Z) {
  if (nvec < 1) return -1;
  Timed timed(Z[0]);
  for (int k = 0; k < nvec; ++k) constant(c, Z[k]);
  return 0;
}

int wrms_norm_vector_array(int nvec, N_Vector* X, N_Vector* W, double* norms) {
  if (nvec < 1) return -1;
  Timed timed(X[0]);
  for (int k = 0; k < nvec; ++k) norms[k] = wrms_norm(X[k], W[k]);
  return 0;
}

int wrms_norm_mask_vector_array(int nvec, N_Vector* X, N_Vector* W, N_Vector id, double* norms) {
  if (nvec < 1) return -1;
  Timed timed(X[0]);
  for (int k = 0; k < nvec; ++k) norms[k] = wrms_norm_mask(X[k], W[k], id);
  return 0;
}

int scale_add_multi_vector_array(int nvec, int nsum, double* a, N_Vector* X, N_Vector** Y, N_Vector** Z) {
  if (nvec < 1 || nsum < 1) return -1;
  Timed timed(X[0]);
  std::vector<N_Vector> ys(static_cast<std::size_t>(nsum)), zs(static_cast<std::size_t>(nsum));
  for (int v = 0; v < nvec; ++v) {
    for (int j = 0; j < nsum; ++j) {
      ys[j] = Y[j][v];
      zs[j] = Z[j][v];
    }
    scale_add_multi(nsum, a, X[v], ys.data(), zs.data());
  }
  return 0;
}

int linear_combination_vector_array(int nvec, int nsum, double* c, N_Vector** X, N_Vector* Z) {
  if (nvec < 1 || nsum < 1) return -1;
  Timed timed(Z[0]);
  std::vector<N_Vector> xs(static_cast<std::size_t>(nsum));
  for (int v = 0; v < nvec; ++v) {
    for (int j = 0; j < nsum; ++j) xs[j] = X[j][v];
    linear_combination(nsum, c, xs.data(), Z[v]);
  }
  return 0;
}

int dot_prod_multi_local(int nvec, N_Vector x, N_Vector* Y, double* dots) { return dot_prod_multi(nvec, x, Y, dots); }

// ---- construction ------------------------------------------------------------------------

void attach_ops(N_Vector v) {
  N_Vector_Ops o = v->ops;
  o->nvgetvectorid = get_id;
  o->nvclone = clone;
  o->nvcloneempty = clone_empty;
  o->nvdestroy = destroy;
  o->nvspace = space;
  o->nvgetarraypointer = get_data;
  o->nvsetarraypointer = set_data;
  o->nvgetcommunicator = get_communicator;
  o->nvgetlength = get_length;
  o->nvgetlocallength = get_length;
  o->nvlinearsum = linear_sum;
  o->nvconst = constant;
  o->nvprod = prod;
  o->nvdiv = div;
  o->nvscale = scale;
  o->nvabs = abs;
  o->nvinv = inv;
  o->nvaddconst = add_const;
  o->nvdotprod = dot;
  o->nvmaxnorm = max_norm;
  o->nvwrmsnorm = wrms_norm;
  o->nvwrmsnormmask = wrms_norm_mask;
  o->nvmin = min_value;
  o->nvwl2norm = wl2_norm;
  o->nvl1norm = l1_norm;
  o->nvcompare = compare;
  o->nvinvtest = inv_test;
  o->nvconstrmask = constr_mask;
  o->nvminquotient = min_quotient;
  o->nvlinearcombination = linear_combination;
  o->nvscaleaddmulti = scale_add_multi;
  o->nvdotprodmulti = dot_prod_multi;
  o->nvlinearsumvectorarray = linear_sum_vector_array;
  o->nvscalevectorarray = scale_vector_array;
  o->nvconstvectorarray = const_vector_array;
  o->nvwrmsnormvectorarray = wrms_norm_vector_array;
  o->nvwrmsnormmaskvectorarray = wrms_norm_mask_vector_array;
  o->nvscaleaddmultivectorarray = scale_add_multi_vector_array;
  o->nvlinearcombinationvectorarray = linear_combination_vector_array;
  o->nvdotprodlocal = dot;
  o->nvmaxnormlocal = max_norm;
  o->nvminlocal = min_value;
  o->nvl1normlocal = l1_norm;
  o->nvinvtestlocal = inv_test;
  o->nvconstrmasklocal = constr_mask;
  o->nvminquotientlocal = min_quotient;
  o->nvwsqrsumlocal = wsqrsum;
  o->nvwsqrsummasklocal = wsqrsum_mask;
  o->nvdotprodmultilocal = dot_prod_multi_local;
}

N_Vector make_vector(SUNContext ctx, std::size_t n, bool allocate, int threads, std::shared_ptr<VectorTimes> times) {
  N_Vector v = N_VNewEmpty(ctx);
  if (!v) return nullptr;
  attach_ops(v);
  auto* c = new (std::nothrow) Content;
  if (!c) {
    N_VFreeEmpty(v);
    return nullptr;
  }
  c->length = n;
  c->threads = threads;
  c->times = std::move(times);
  v->content = c;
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

N_Vector clone_empty(N_Vector w) {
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
  v->content = c;
  return v;
}

}  // namespace

N_Vector new_state_vector(SUNContext ctx, std::size_t length, int threads, std::shared_ptr<VectorTimes> times) {
  return make_vector(ctx, length, true, threads, std::move(times));
}

bool is_state_vector(N_Vector v) { return v && v->ops && v->ops->nvgetvectorid == get_id; }

bool error_weights(N_Vector y_given, double rtol, double atol, N_Vector w_given) {
  // An MPIPlusX vector's weights are its local vector's (on its threads, this rank's values).
  N_Vector y = local_vector(y_given), w = local_vector(w_given);
  const std::size_t n = local_length(y);
  const double* yd = N_VGetArrayPointer(y);
  double* wd = N_VGetArrayPointer(w);
  // Each operation rounded as SUNDIALS' sequence rounds it (no contraction in this file).
  auto weight = [=](std::size_t i) { wd[i] = 1.0 / (rtol * std::abs(yd[i]) + atol); };
  if (is_state_vector(y) && is_state_vector(w)) {
    Timed timed(w);
    if (atol <= 0.0) {  // SUNDIALS tests the denominators only then
      const double m = extreme(y, std::numeric_limits<double>::infinity(),
                               [=](std::size_t i) { return rtol * std::abs(yd[i]) + atol; },
                               [](double a, double b) { return a < b; });
      if (m <= 0.0) return false;
    }
    each(w, weight);
    return true;
  }
  if (atol <= 0.0)
    for (std::size_t i = 0; i < n; ++i)
      if (!(rtol * std::abs(yd[i]) + atol > 0.0)) return false;
  for (std::size_t i = 0; i < n; ++i) weight(i);
  return true;
}

void set_state_vector_threads(N_Vector v, int threads) {
  if (is_state_vector(v)) C(v)->threads = threads;
}

}  // namespace sphark
