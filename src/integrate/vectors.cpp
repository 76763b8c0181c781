// The state's vectors (include/sphark/integrate/vectors.hpp).
#include "sphark/integrate/vectors.hpp"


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
  Vector v(new_state_vector(ctx_, length, threads_, times_));
  if (!v) throw std::runtime_error("cannot allocate a state vector of " + std::to_string(length) + " values");
  return v;
}

Vector StateVectors::make(std::span<const double> values) const {
  Vector v = make(values.size());
  std::copy(values.begin(), values.end(), vector_data(v.get()));
  return v;
}

}  // namespace sphark
