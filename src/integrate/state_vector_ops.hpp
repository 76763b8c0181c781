// The element-wise operations, reductions and fused operations of sphark's N_Vector
// (state_vector.cpp has the design), compiled once per instruction set: included by
// state_vector_ops.cpp (baseline), state_vector_ops_avx2.cpp and state_vector_ops_avx512.cpp
// with SPHARK_VECTOR_ISA naming the namespace. Everything it includes comes before the target
// pragma, so shared inline code stays baseline (tests/build/isa_symbols.sh checks the objects).
// The builds give bitwise the same results: every file is compiled with -ffp-contract=off (no
// fused multiply-add replaces a product and a sum), an element gets the same IEEE operations
// whatever the vector width, and a reduction's order is fixed by its lanes and blocks, not by
// the width. Measured (shock_tube_2d with CVODE, one thread): see docs/integrators.md.
#ifndef SPHARK_VECTOR_ISA
#error "define SPHARK_VECTOR_ISA before including state_vector_ops.hpp"
#endif
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <initializer_list>
#include <limits>
#include <new>
#include <type_traits>
#include <vector>

#include "state_vector_core.hpp"

#if defined(SPHARK_VECTOR_AVX2)
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2")
#endif
#elif defined(SPHARK_VECTOR_AVX512)
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512vl,avx512dq,avx2"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512vl,avx512dq,avx2,prefer-vector-width=512")
#endif
#endif

namespace sphark::state_vector::SPHARK_VECTOR_ISA {
namespace {

template <class F>
void run_op(const void* f, std::size_t b, std::size_t e) {
  const F g = *std::launder(static_cast<const F*>(f));
#pragma omp simd
  for (std::size_t i = b; i < e; ++i) g(i);
}

// True when z and every vector of `in` are of one family, whose queue z's operation can then
// join; otherwise their queues are run (the operation runs at once, after them).
bool joins(N_Vector z, const N_Vector* in, std::size_t n_in) {
  Pending* p = C(z)->pending.get();
  bool one = p != nullptr;
  for (std::size_t k = 0; k < n_in; ++k) one = one && C(in[k])->pending.get() == p;
  if (one) return true;
  settle(z);
  for (std::size_t k = 0; k < n_in; ++k) settle(in[k]);
  return false;
}

// z[i] = f(i) for every i, on the vector's threads: queued behind the family's operations when
// z and the operands `in` are of one family, else at once.
template <class F>
void each(N_Vector v, const N_Vector* in, std::size_t n_in, F f) {
  if (joins(v, in, n_in)) {
    static_assert(sizeof(F) <= Pending::bytes && std::is_trivially_copyable_v<F>);
    Pending& p = *C(v)->pending;
    if (p.count == Pending::capacity) run_pending(p);
    Pending::Op& op = p.ops[p.count++];
    new (op.f) F(f);
    op.run = &run_op<F>;
    p.threads = threads_for(v);
    return;
  }
  const std::size_t n = N(v);
  const int nt = threads_for(v);
  if (nt == 1) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
#pragma omp parallel for simd num_threads(nt) schedule(static)
  for (std::size_t i = 0; i < n; ++i) f(i);
}
template <class F>
void each(N_Vector v, std::initializer_list<N_Vector> in, F f) {
  each(v, in.begin(), in.size(), f);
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

// ---- element-wise operations (the serial vector's expressions) ---------------------------

void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
  Timed timed(z);
  const double *xd = R(x), *yd = R(y);
  double* zd = R(z);
  if (b == 1.0 && z == y) return each(z, {x, y}, [=](std::size_t i) { zd[i] = a * xd[i] + zd[i]; });  // y <- a x + y
  if (a == 1.0 && z == x) return each(z, {x, y}, [=](std::size_t i) { zd[i] = b * yd[i] + zd[i]; });  // x <- b y + x
  if (a == 1.0 && b == 1.0) return each(z, {x, y}, [=](std::size_t i) { zd[i] = xd[i] + yd[i]; });
  if (a == 1.0 && b == -1.0) return each(z, {x, y}, [=](std::size_t i) { zd[i] = xd[i] - yd[i]; });
  if (a == -1.0 && b == 1.0) return each(z, {x, y}, [=](std::size_t i) { zd[i] = yd[i] - xd[i]; });
  if (a == 1.0) return each(z, {x, y}, [=](std::size_t i) { zd[i] = b * yd[i] + xd[i]; });
  if (b == 1.0) return each(z, {x, y}, [=](std::size_t i) { zd[i] = a * xd[i] + yd[i]; });
  if (a == -1.0) return each(z, {x, y}, [=](std::size_t i) { zd[i] = b * yd[i] - xd[i]; });
  if (b == -1.0) return each(z, {x, y}, [=](std::size_t i) { zd[i] = a * xd[i] - yd[i]; });
  if (a == b) return each(z, {x, y}, [=](std::size_t i) { zd[i] = a * (xd[i] + yd[i]); });
  if (a == -b) return each(z, {x, y}, [=](std::size_t i) { zd[i] = a * (xd[i] - yd[i]); });
  each(z, {x, y}, [=](std::size_t i) { zd[i] = (a * xd[i]) + (b * yd[i]); });
}

void constant(double c, N_Vector z) {
  Timed timed(z);
  double* zd = R(z);
  each(z, {}, [=](std::size_t i) { zd[i] = c; });
}

void prod(N_Vector x, N_Vector y, N_Vector z) {
  Timed timed(z);
  const double *xd = R(x), *yd = R(y);
  double* zd = R(z);
  each(z, {x, y}, [=](std::size_t i) { zd[i] = xd[i] * yd[i]; });
}

void div(N_Vector x, N_Vector y, N_Vector z) {
  Timed timed(z);
  const double *xd = R(x), *yd = R(y);
  double* zd = R(z);
  each(z, {x, y}, [=](std::size_t i) { zd[i] = xd[i] / yd[i]; });
}

void scale(double c, N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = R(x);
  double* zd = R(z);
  if (z == x) return each(z, {x}, [=](std::size_t i) { zd[i] = c * zd[i]; });
  if (c == 1.0) return each(z, {x}, [=](std::size_t i) { zd[i] = xd[i]; });
  if (c == -1.0) return each(z, {x}, [=](std::size_t i) { zd[i] = -xd[i]; });
  each(z, {x}, [=](std::size_t i) { zd[i] = c * xd[i]; });
}

void abs(N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = R(x);
  double* zd = R(z);
  each(z, {x}, [=](std::size_t i) { zd[i] = std::abs(xd[i]); });
}

void inv(N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = R(x);
  double* zd = R(z);
  each(z, {x}, [=](std::size_t i) { zd[i] = 1.0 / xd[i]; });
}

void add_const(N_Vector x, double b, N_Vector z) {
  Timed timed(z);
  const double* xd = R(x);
  double* zd = R(z);
  each(z, {x}, [=](std::size_t i) { zd[i] = xd[i] + b; });
}

void compare(double c, N_Vector x, N_Vector z) {
  Timed timed(z);
  const double* xd = R(x);
  double* zd = R(z);
  each(z, {x}, [=](std::size_t i) { zd[i] = std::abs(xd[i]) >= c ? 1.0 : 0.0; });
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
  double* zd = R(z);
  int k = 0;
  while (k < nvec) {
    const bool first = k == 0;
    const int m = std::min(4, nvec - k);
    const double* x0 = R(X[k]);
    const double* x1 = m > 1 ? R(X[k + 1]) : nullptr;
    const double* x2 = m > 2 ? R(X[k + 2]) : nullptr;
    const double* x3 = m > 3 ? R(X[k + 3]) : nullptr;
    const double c0 = c[k], c1 = m > 1 ? c[k + 1] : 0.0, c2 = m > 2 ? c[k + 2] : 0.0, c3 = m > 3 ? c[k + 3] : 0.0;
    auto pass = [&](auto terms, auto from_z) {
      constexpr int M = decltype(terms)::value;
      constexpr bool Z = decltype(from_z)::value;
      each(z, X + k, static_cast<std::size_t>(m), [=](std::size_t i) {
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
  const double* xd = R(x);
  for (int k = 0; k < nvec; ++k) {
    const double* yd = R(Y[k]);
    double* zd = R(Z[k]);
    const double ak = a[k];
    each(Z[k], {x, Y[k]}, [=](std::size_t i) { zd[i] = ak * xd[i] + yd[i]; });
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

}  // namespace

void attach(N_Vector_Ops o) {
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

bool weights(N_Vector y, double rtol, double atol, N_Vector w) {
  Timed timed(w);
  const double* yd = R(y);
  double* wd = R(w);
  if (atol <= 0.0) {  // SUNDIALS tests the denominators only then
    settle(y);
    const double m = extreme(y, std::numeric_limits<double>::infinity(),
                             [=](std::size_t i) { return rtol * std::abs(yd[i]) + atol; },
                             [](double a, double b) { return a < b; });
    if (m <= 0.0) return false;
  }
  // Each operation rounded as SUNDIALS' sequence rounds it (no contraction).
  each(w, {y}, [=](std::size_t i) { wd[i] = 1.0 / (rtol * std::abs(yd[i]) + atol); });
  return true;
}

}  // namespace sphark::state_vector::SPHARK_VECTOR_ISA

#if defined(SPHARK_VECTOR_AVX2) || defined(SPHARK_VECTOR_AVX512)
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif
