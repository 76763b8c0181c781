// Vector arithmetic of the hand-rolled integrators on serial N_Vectors, run on the system's
// threads. Each element is computed alone (no reduction), so the result is bitwise the same
// for any thread count — and the same as N_VLinearSum_Serial's, whose special cases
// (a = 1, b = 1) compute the same expressions. At ~30000 particles the two serial
// N_VLinearSum of an rk2 step were ~7% of a two-thread run's time, with the second thread idle.
#pragma once
#include <nvector/nvector_serial.h>
#include <omp.h>

#include <cstddef>

namespace sphark::detail {

// Below this many doubles a parallel region costs more than it saves.
inline constexpr std::size_t min_parallel_elements = 1u << 15;

// z = a x + b y (z may be x or y).
inline void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z, int threads) {
  const auto n = static_cast<std::size_t>(N_VGetLength(z));
  const double* xd = N_VGetArrayPointer(x);
  const double* yd = N_VGetArrayPointer(y);
  double* zd = N_VGetArrayPointer(z);
  const int nt = n < min_parallel_elements ? 1 : threads > 0 ? threads : omp_get_max_threads();
  if (a == 1.0) {
#pragma omp parallel for simd num_threads(nt) schedule(static)
    for (std::size_t i = 0; i < n; ++i) zd[i] = xd[i] + b * yd[i];
  } else {
#pragma omp parallel for simd num_threads(nt) schedule(static)
    for (std::size_t i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
  }
}

}  // namespace sphark::detail
