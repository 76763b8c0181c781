// The SUNDIALS-signature entry point of the Rhs (include/sphark/rhs.hpp).
#include "sphark/rhs.hpp"

#include "sphark/integrate/vectors.hpp"

namespace sphark {

int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  auto* system = static_cast<OdeSystem*>(user_data);
  if (!system || local_length(y) != system->state_size() || local_length(ydot) != system->state_size()) return -1;
  try {
    return system->evaluate(t, vector_data(y), vector_data(ydot));
  } catch (...) {
    return -1;  // SUNDIALS: unrecoverable
  }
}

}  // namespace sphark
