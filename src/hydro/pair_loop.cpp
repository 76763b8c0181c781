// The dispatch from the runtime parameters to a compiled pair loop (pair_loop.hpp): kernel and
// instruction set here, dimension and features in pair_traversal.hpp. The AVX2 + FMA builds
// are chosen when the CPU has both (SPHARK_KERNEL=baseline in the environment forces the
// portable one, for comparison).
#include "pair_loop.hpp"

#include <cstdlib>
#include <cstring>

namespace sphark::hydro {

#define SPHARK_DECLARE_PAIR_LOOPS(isa)                                       \
  namespace isa {                                                            \
  std::unique_ptr<PairLoop> make_cubic_spline(const PhysicsParameters& p);   \
  std::unique_ptr<PairLoop> make_quintic_spline(const PhysicsParameters& p); \
  std::unique_ptr<PairLoop> make_wendland_c2(const PhysicsParameters& p);    \
  std::unique_ptr<PairLoop> make_wendland_c4(const PhysicsParameters& p);    \
  }
SPHARK_DECLARE_PAIR_LOOPS(baseline)
SPHARK_DECLARE_PAIR_LOOPS(avx2)
#undef SPHARK_DECLARE_PAIR_LOOPS

namespace {
bool use_avx2() {
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
  if (const char* k = std::getenv("SPHARK_KERNEL"); k && std::strcmp(k, "baseline") == 0) return false;
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;  // the avx2 files hold baseline code then; either is fine
#endif
}

}  // namespace

std::unique_ptr<PairLoop> make_pair_loop(const PhysicsParameters& p) {
  if (!(p.h > 0.0)) throw std::invalid_argument("make_pair_loop: smoothing length h must be > 0");
  const bool fast = use_avx2();
  switch (p.kernel) {
    case KernelKind::cubic_spline: return fast ? avx2::make_cubic_spline(p) : baseline::make_cubic_spline(p);
    case KernelKind::quintic_spline: return fast ? avx2::make_quintic_spline(p) : baseline::make_quintic_spline(p);
    case KernelKind::wendland_c2: return fast ? avx2::make_wendland_c2(p) : baseline::make_wendland_c2(p);
    case KernelKind::wendland_c4: return fast ? avx2::make_wendland_c4(p) : baseline::make_wendland_c4(p);
  }
  throw std::invalid_argument("make_pair_loop: unknown kernel");
}

}  // namespace sphark::hydro
