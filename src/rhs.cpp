// The SPH right-hand side (SPEC (6)–(12), (23)–(24)): the implementation is src/rhs_impl.hpp,
// compiled here for the baseline instruction set and in rhs_avx2.cpp with AVX2 + FMA; the
// variant is chosen once per System, at construction, from the CPU (SPHARK_KERNEL=baseline
// in the environment forces the portable one, for comparison).
#define SPHARK_KERNEL_ISA baseline
#include "rhs_impl.hpp"

#include <cstdlib>
#include <cstring>

namespace sphark {

namespace avx2 {
std::unique_ptr<System> make_system_for(PhysicsParameters p, ParticleConstants c);
bool compiled();
}  // namespace avx2

namespace {
bool use_avx2() {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  if (const char* k = std::getenv("SPHARK_KERNEL"); k && std::strcmp(k, "baseline") == 0) return false;
  return avx2::compiled() && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}
}  // namespace

std::unique_ptr<System> make_system(PhysicsParameters params, ParticleConstants constants) {
  if (constants.mass.size() != constants.id.size())
    throw std::invalid_argument("make_system: mass and id arrays differ in length");
  if (!(params.h > 0.0)) throw std::invalid_argument("make_system: smoothing length h must be > 0");
  if (use_avx2()) return avx2::make_system_for(std::move(params), std::move(constants));
  return baseline::make_system_for(std::move(params), std::move(constants));
}

int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  auto* system = static_cast<OdeSystem*>(user_data);
  if (N_VGetLength(y) != static_cast<sunindextype>(system->state_size()) ||
      N_VGetLength(ydot) != static_cast<sunindextype>(system->state_size()))
    return -1;
  try {
    return system->evaluate(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  } catch (...) {
    return -1;  // SUNDIALS: unrecoverable
  }
}

}  // namespace sphark
