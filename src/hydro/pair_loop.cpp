// The dispatch from the runtime parameters to a compiled pair loop (pair_loop.hpp): kernel and
// instruction set here, dimension and features in pair_traversal.hpp. The AVX2 + FMA builds
// are chosen when the CPU has both (SPHARK_KERNEL=baseline in the environment forces the
// portable one, for comparison).
#include "pair_loop.hpp"

#include <cstdlib>
#include <cstring>

namespace sphark::hydro {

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
  return with_kernel_template(p.kernel, [&]<template <int> class Kernel>() {
    return fast ? avx2::make<Kernel>(p) : baseline::make<Kernel>(p);
  });
}

}  // namespace sphark::hydro
