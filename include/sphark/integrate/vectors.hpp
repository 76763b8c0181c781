// The one place that creates the state's vectors (N_Vector) and the SUNDIALS context of a run
// (DESIGN.md: "the one vector factory"). Every integrator takes its vectors from a
// StateVectors. The vector is sphark's own (src/integrate/state_vector.cpp): every operation on
// the Rhs's threads, element-wise ones bitwise those of SUNDIALS' serial vector, reductions
// summed in fixed blocks so that a result does not depend on the thread count; the fused and
// vector-array operations are on. It is the node-local vector an MPI vector (N_VMake_MPIPlusX)
// wraps: given an MPI communicator (a run launched by mpirun), the vectors made here are
// SUNDIALS' MPIPlusX vectors over it, whose norms and dot products are global; given the serial
// one, they are sphark's vector itself.
#pragma once

#include <sundials/sundials_context.h>
#include <sundials/sundials_nvector.h>

#include <cstddef>
#include <memory>
#include <span>

#include "sphark/parallel/communicator.hpp"

namespace sphark {

// Wall time of the vector operations of a run (`sphark run -v`).
struct VectorTimes {
  double seconds = 0.0;
  long calls = 0;
  int depth = 0;  // nesting (an operation built on others is timed once)
};

// Owns an N_Vector (N_VDestroy at the end).
struct VectorDeleter {
  void operator()(N_Vector v) const {
    if (v) N_VDestroy(v);
  }
};
using Vector = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;

// The number of values this process holds (the vector's local length: SUNDIALS 6.4's serial
// vector does not implement N_VGetLocalLength, where it equals N_VGetLength; an MPIPlusX vector's
// is that of its local vector), and its data (an MPIPlusX vector's: the local vector's).
std::size_t local_length(N_Vector v);
double* vector_data(N_Vector v);
// The node-local vector of an MPIPlusX vector; any other vector itself.
N_Vector local_vector(N_Vector v);
inline std::span<double> values(N_Vector v) { return {vector_data(v), local_length(v)}; }

// sphark's vector of `length` values (uninitialised) on `threads` threads (0: OpenMP's default),
// its operations timed into `times` (may be null); null if memory runs out.
N_Vector new_state_vector(SUNContext ctx, std::size_t length, int threads, std::shared_ptr<VectorTimes> times);
bool is_state_vector(N_Vector v);

// The error weights of scalar tolerances, w_i = 1 / (rtol |y_i| + atol), in one pass over the
// state (ARKODE's and CVODE's own functions make four: |y|, × rtol, + atol, 1/x, rounded as
// here: bitwise the same weights), on the vector's threads. False, w undefined, when atol ≤ 0
// and some rtol |y_i| + atol is not > 0 (SUNDIALS' test; on this rank's values: the integrators
// call it on every rank). Any vector with an array, an MPIPlusX one over this rank's values.
bool error_weights(N_Vector y, double rtol, double atol, N_Vector w);

class StateVectors {
 public:
  // A new SUNDIALS context (of `comm` under MPI: one per rank); the vectors' operations on
  // `threads` threads (0: OpenMP's default); MPIPlusX vectors over `comm` when it is an MPI
  // communicator. Every rank of `comm` must make its vectors together (the MPI vector's global
  // length is a reduction).
  explicit StateVectors(int threads = 0, parallel::Communicator comm = {});
  ~StateVectors();
  StateVectors(const StateVectors&) = delete;
  StateVectors& operator=(const StateVectors&) = delete;

  SUNContext context() const { return ctx_; }
  int threads() const { return threads_; }
  const parallel::Communicator& communicator() const { return comm_; }
  // The time spent in the operations of every vector made here.
  const VectorTimes& times() const { return *times_; }
  void reset_times() { *times_ = VectorTimes{}; }

  // A vector of `length` values (uninitialised), and one holding a copy of `values`.
  Vector make(std::size_t length) const;
  Vector make(std::span<const double> values) const;

 private:
  SUNContext ctx_ = nullptr;
  int threads_ = 0;
  parallel::Communicator comm_;
  std::shared_ptr<VectorTimes> times_ = std::make_shared<VectorTimes>();
};

}  // namespace sphark
