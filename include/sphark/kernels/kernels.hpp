// The kernels sphark offers (case key sph.kernel) and the one dispatch from the runtime name
// to a compile-time kernel type. Adding a kernel: a header in kernels/ (radial_kernel.hpp says
// what it defines), its KernelKind, one line in kernel_kinds and one in each of the two
// dispatches below, and the six files that compile its pair loops, one per instruction set for
// each scheme (src/hydro/pair_loop_NAME.cpp, _avx2.cpp, _avx512.cpp and
// src/hydro/modern_loop_NAME.cpp, _avx2.cpp, _avx512.cpp, a few lines each). The case reader, the
// Rhs, the set-up and the kernel tests pick it up from here.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

#include "sphark/kernels/cubic_spline.hpp"
#include "sphark/kernels/quintic_spline.hpp"
#include "sphark/kernels/wendland_c2.hpp"
#include "sphark/kernels/wendland_c4.hpp"
#include "sphark/kernels/wendland_c6.hpp"

namespace sphark {

enum class KernelKind { cubic_spline, quintic_spline, wendland_c2, wendland_c4, wendland_c6 };

struct KernelInfo {
  KernelKind kind;
  std::string_view name;
  double support;  // in units of h
};

inline constexpr std::array kernel_kinds{
    KernelInfo{KernelKind::cubic_spline, CubicSpline<1>::name, CubicSpline<1>::support},
    KernelInfo{KernelKind::quintic_spline, QuinticSpline<1>::name, QuinticSpline<1>::support},
    KernelInfo{KernelKind::wendland_c2, WendlandC2<1>::name, WendlandC2<1>::support},
    KernelInfo{KernelKind::wendland_c4, WendlandC4<1>::name, WendlandC4<1>::support},
    KernelInfo{KernelKind::wendland_c6, WendlandC6<1>::name, WendlandC6<1>::support},
};

inline const KernelInfo& kernel_info(KernelKind k) {
  for (const auto& i : kernel_kinds)
    if (i.kind == k) return i;
  throw std::invalid_argument("unknown kernel");
}

// Calls f(static_cast<K*>(nullptr)) with K the kernel type of `kind` in dimension D: the
// pointer only carries the type (std::remove_pointer_t<decltype(k)>).
template <int D, class F>
decltype(auto) with_kernel(KernelKind kind, F&& f) {
  switch (kind) {
    case KernelKind::cubic_spline: return f(static_cast<CubicSpline<D>*>(nullptr));
    case KernelKind::quintic_spline: return f(static_cast<QuinticSpline<D>*>(nullptr));
    case KernelKind::wendland_c2: return f(static_cast<WendlandC2<D>*>(nullptr));
    case KernelKind::wendland_c4: return f(static_cast<WendlandC4<D>*>(nullptr));
    case KernelKind::wendland_c6: return f(static_cast<WendlandC6<D>*>(nullptr));
  }
  throw std::invalid_argument("unknown kernel");
}

// Calls f.template operator()<K>() with K the kernel template (CubicSpline, …) of `kind`, for
// code instantiated once per kernel for every dimension (the pair loops).
template <class F>
decltype(auto) with_kernel_template(KernelKind kind, F&& f) {
  switch (kind) {
    case KernelKind::cubic_spline: return f.template operator()<CubicSpline>();
    case KernelKind::quintic_spline: return f.template operator()<QuinticSpline>();
    case KernelKind::wendland_c2: return f.template operator()<WendlandC2>();
    case KernelKind::wendland_c4: return f.template operator()<WendlandC4>();
    case KernelKind::wendland_c6: return f.template operator()<WendlandC6>();
  }
  throw std::invalid_argument("unknown kernel");
}

// A kernel object of `kind` for runtime use outside the pair loop (set-up, analysis): W and
// (1/r) dW/dr for a given h.
template <int D>
class AnyKernel {
 public:
  AnyKernel(KernelKind kind, double h) : kind_(kind), h_(h) {}
  double value(double r) const {
    return with_kernel<D>(kind_, [&](auto* k) { return std::remove_pointer_t<decltype(k)>(h_).value(r); });
  }
  double gradient_factor(double r) const {
    return with_kernel<D>(kind_, [&](auto* k) { return std::remove_pointer_t<decltype(k)>(h_).gradient_factor(r); });
  }
  double support_radius() const { return kernel_info(kind_).support * h_; }
  double h() const { return h_; }

 private:
  KernelKind kind_;
  double h_;
};

}  // namespace sphark
