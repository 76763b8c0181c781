// The dispatch from the runtime parameters to a compiled pair loop (pair_loop.hpp): kernel and
// instruction set here (for either scheme), dimension and features in pair_traversal.hpp and
// modern_traversal.hpp. The best instruction set
// the CPU has is chosen: AVX-512 (F, VL, DQ: bitwise the AVX2 build's results, 4-5% faster),
// AVX2 + FMA, or the portable build; SPHARK_KERNEL=baseline|avx2|avx512 in the environment
// asks for one (for comparison).
#include "pair_loop.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace sphark::hydro {

std::string pair_loop_isa() {
  bool avx2 = false, avx512 = false;
#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
  avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  avx512 = avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
           __builtin_cpu_supports("avx512dq");
#endif
  // (Other compilers or CPUs: the avx2 and avx512 files hold baseline code; "baseline" is named.)
  const char* want = std::getenv("SPHARK_KERNEL");
  if (!want || !*want) return avx512 ? "avx512" : avx2 ? "avx2" : "baseline";
  const std::string w = want;
  if (w == "baseline" || (w == "avx2" && avx2) || (w == "avx512" && avx512)) return w;
  if (w == "avx2" || w == "avx512")
    throw std::invalid_argument("SPHARK_KERNEL=" + w + ": this CPU does not have " +
                                (w == "avx2" ? "AVX2 and FMA" : "AVX-512 F, VL and DQ"));
  throw std::invalid_argument("SPHARK_KERNEL=" + w + ": expected baseline, avx2 or avx512");
}

std::unique_ptr<PairLoop> make_pair_loop(const PhysicsParameters& p) {
  if (!(p.h > 0.0)) throw std::invalid_argument("make_pair_loop: smoothing length h must be > 0");
  const std::string isa = pair_loop_isa();
  return with_kernel_template(p.kernel, [&]<template <int> class Kernel>() {
    const bool modern = p.scheme.modern();
    if (isa == "avx512") return modern ? avx512::make_modern<Kernel>(p) : avx512::make<Kernel>(p);
    if (isa == "avx2") return modern ? avx2::make_modern<Kernel>(p) : avx2::make<Kernel>(p);
    return modern ? baseline::make_modern<Kernel>(p) : baseline::make<Kernel>(p);
  });
}

}  // namespace sphark::hydro
