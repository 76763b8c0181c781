// The state's vectors (include/sphark/integrate/vectors.hpp).
#include "sphark/integrate/vectors.hpp"

#include <nvector/nvector_serial.h>
#include <omp.h>

#include <algorithm>
#include <stdexcept>

namespace sphark {

std::size_t local_length(N_Vector v) {
  if (v->ops->nvgetlocallength) return static_cast<std::size_t>(v->ops->nvgetlocallength(v));
  return static_cast<std::size_t>(N_VGetLength(v));
}

double* vector_data(N_Vector v) { return N_VGetArrayPointer(v); }

StateVectors::StateVectors(int threads) : threads_(threads) {
  if (SUNContext_Create(nullptr, &ctx_) != 0) throw std::runtime_error("SUNContext_Create failed");
}

StateVectors::~StateVectors() { SUNContext_Free(&ctx_); }

Vector StateVectors::make(std::size_t length) const {
  Vector v(N_VNew_Serial(static_cast<sunindextype>(length), ctx_));
  if (!v) throw std::runtime_error("N_VNew_Serial failed (" + std::to_string(length) + " values)");
  return v;
}

Vector StateVectors::make(std::span<const double> values) const {
  Vector v = make(values.size());
  std::copy(values.begin(), values.end(), vector_data(v.get()));
  return v;
}

// Below this many values a parallel region costs more than it saves. At ~30000 particles the
// two serial linear sums of an rk2 step were ~7% of a two-thread run's time, with the second
// thread idle. Each element is computed alone (no reduction), so the result is bitwise the
// same for any thread count — and the same as N_VLinearSum_Serial's, whose special cases
// (a = 1, b = 1) compute the same expressions.
namespace {
constexpr std::size_t min_parallel_elements = 1u << 15;
}

void StateVectors::linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) const {
  const std::size_t n = local_length(z);
  const double* xd = vector_data(x);
  const double* yd = vector_data(y);
  double* zd = vector_data(z);
  const int nt = n < min_parallel_elements ? 1 : threads_ > 0 ? threads_ : omp_get_max_threads();
  if (a == 1.0) {
#pragma omp parallel for simd num_threads(nt) schedule(static)
    for (std::size_t i = 0; i < n; ++i) zd[i] = xd[i] + b * yd[i];
  } else {
#pragma omp parallel for simd num_threads(nt) schedule(static)
    for (std::size_t i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
  }
}

}  // namespace sphark
