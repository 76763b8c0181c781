// The state's vectors (include/sphark/integrate/vectors.hpp).
#include "sphark/integrate/vectors.hpp"

#ifdef SPHARK_HAVE_MPI
#include <nvector/nvector_mpiplusx.h>
#endif

#include <algorithm>
#include <stdexcept>
#include <string>

namespace sphark {

std::size_t local_length(N_Vector v) {
  if (v->ops->nvgetlocallength) return static_cast<std::size_t>(v->ops->nvgetlocallength(v));
  return static_cast<std::size_t>(N_VGetLength(v));
}

double* vector_data(N_Vector v) { return N_VGetArrayPointer(v); }

N_Vector local_vector(N_Vector v) {
#ifdef SPHARK_HAVE_MPI
  if (v && v->ops && v->ops->nvgetvectorid && N_VGetVectorID(v) == SUNDIALS_NVEC_MPIPLUSX)
    return N_VGetLocalVector_MPIPlusX(v);
#endif
  return v;
}

StateVectors::StateVectors(int threads, parallel::Communicator comm) : threads_(threads), comm_(comm) {
#ifdef SPHARK_HAVE_MPI
  // SUNContext_Create takes a pointer to the communicator (SUNDIALS 6.x); null when serial. It
  // does not keep the pointer (6.4.1's sundials_context.c hands it only to a profiler or logger
  // built with MPI, neither in Debian's build), so a local copy is enough.
  MPI_Comm c = comm_.mpi_comm();
  void* sun_comm = comm_.is_mpi() ? static_cast<void*>(&c) : nullptr;
#else
  void* sun_comm = nullptr;
#endif
  if (SUNContext_Create(sun_comm, &ctx_) != 0) throw std::runtime_error("SUNContext_Create failed");
}

StateVectors::~StateVectors() { SUNContext_Free(&ctx_); }

Vector StateVectors::make(std::size_t length) const {
  Vector local(new_state_vector(ctx_, length, threads_, times_));
  if (!local) throw std::runtime_error("cannot allocate a state vector of " + std::to_string(length) + " values");
#ifdef SPHARK_HAVE_MPI
  if (comm_.is_mpi()) {
    // N_VMake_MPIPlusX leaves `local` to its owner; a clone of the wrapper owns its own local
    // vector (N_VDestroy frees both), so the clone is what a Vector holds.
    Vector wrapper(N_VMake_MPIPlusX(comm_.mpi_comm(), local.get(), ctx_));
    // On: the vector-array operations forward to sphark's (off, SUNDIALS loops the standard ones).
    if (wrapper && N_VEnableFusedOps_MPIPlusX(wrapper.get(), SUNTRUE) == 0) {
      Vector owned(N_VClone(wrapper.get()));
      if (owned) return owned;
    }
    throw std::runtime_error("cannot make the MPI state vector (N_VMake_MPIPlusX) of " + std::to_string(length) +
                             " values on rank " + std::to_string(comm_.rank()));
  }
#endif
  return local;
}

Vector StateVectors::make(std::span<const double> values) const {
  Vector v = make(values.size());
  std::copy(values.begin(), values.end(), vector_data(v.get()));
  return v;
}

}  // namespace sphark
