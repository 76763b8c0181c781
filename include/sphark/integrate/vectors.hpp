// The one place that creates the state's vectors (N_Vector) and the SUNDIALS context of a run
// (DESIGN.md: "the one vector factory"). Every integrator takes its vectors from a
// StateVectors; the threaded and MPI vectors of later releases replace the serial one here.
#pragma once

#include <sundials/sundials_context.h>
#include <sundials/sundials_nvector.h>

#include <cstddef>
#include <memory>
#include <span>

namespace sphark {

// Owns an N_Vector (N_VDestroy at the end).
struct VectorDeleter {
  void operator()(N_Vector v) const {
    if (v) N_VDestroy(v);
  }
};
using Vector = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;

// The number of values this process holds (the vector's local length: SUNDIALS 6.4's serial
// vector does not implement N_VGetLocalLength, where it equals N_VGetLength), and its data.
std::size_t local_length(N_Vector v);
double* vector_data(N_Vector v);
inline std::span<double> values(N_Vector v) { return {vector_data(v), local_length(v)}; }

class StateVectors {
 public:
  // A new SUNDIALS context; vector arithmetic of sphark's own integrators on `threads` threads
  // (0: OpenMP's default).
  explicit StateVectors(int threads = 0);
  ~StateVectors();
  StateVectors(const StateVectors&) = delete;
  StateVectors& operator=(const StateVectors&) = delete;

  SUNContext context() const { return ctx_; }
  void set_threads(int threads) { threads_ = threads; }
  int threads() const { return threads_; }

  // A vector of `length` values (uninitialised), and one holding a copy of `values`.
  Vector make(std::size_t length) const;
  Vector make(std::span<const double> values) const;

  // z = a x + b y (z may be x or y), element by element on the threads: bitwise the same for
  // any thread count and the same as N_VLinearSum_Serial.
  void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) const;

 private:
  SUNContext ctx_ = nullptr;
  int threads_ = 0;
};

}  // namespace sphark
