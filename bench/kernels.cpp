#include "kernels.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

namespace sphark::bench {
namespace {

// ∫ f(r) dV of a radial function over the ball r < R in D dimensions, by composite Simpson in r
// (the kernels are piecewise polynomials in r with breaks at whole multiples of h: n is a
// multiple of the number of pieces, so each piece is integrated to Simpson's O(Δr⁴)).
template <int D, class F>
double radial_integral(F f, double R) {
  const int n = 6000;
  const double dr = R / n;
  auto g = [&](double r) {
    if constexpr (D == 1) return 2.0 * f(r);
    else if constexpr (D == 2) return 2.0 * std::numbers::pi * r * f(r);
    else return 4.0 * std::numbers::pi * r * r * f(r);
  };
  double s = g(0.0) + g(R);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4.0 : 2.0) * g(i * dr);
  return s * dr / 3.0;
}

// Mean number of lattice points within `support` of a point of the square lattice of spacing 1
// (the point itself excluded).
double lattice_neighbours(int D, double support) {
  const int m = static_cast<int>(std::ceil(support)) + 1;
  long count = 0;
  for (int i = -m; i <= m; ++i)
    for (int j = (D > 1 ? -m : 0); j <= (D > 1 ? m : 0); ++j)
      for (int k = (D > 2 ? -m : 0); k <= (D > 2 ? m : 0); ++k) {
        const double r2 = double(i * i + j * j + k * k);
        count += r2 > 0.0 && r2 < support * support;
      }
  return double(count);
}

template <int D>
void add_dimension(std::vector<KernelProperties>& out, double reference_h_factor) {
  auto sigma_of = [](KernelKind kind) {
    return with_kernel<D>(kind, [](auto* k) {
      using K = std::remove_pointer_t<decltype(k)>;
      const K w(1.0);
      const double second = radial_integral<D>([&](double r) { return r * r * w.value(r); }, K::support);
      return std::sqrt(second / D);
    });
  };
  const double sigma_ref = sigma_of(KernelKind::cubic_spline) * reference_h_factor;
  for (const auto& info : kernel_kinds) {
    KernelProperties p;
    p.kernel = info.kind;
    p.dimension = D;
    p.integral = with_kernel<D>(info.kind, [](auto* k) {
      using K = std::remove_pointer_t<decltype(k)>;
      const K w(1.0);
      return radial_integral<D>([&](double r) { return w.value(r); }, K::support);
    });
    p.sigma_over_h = sigma_of(info.kind);
    p.support = info.support;
    p.equal_sigma_h = sigma_ref / p.sigma_over_h;
    p.neighbours = lattice_neighbours(D, p.support * p.equal_sigma_h);
    out.push_back(p);
  }
}

}  // namespace

std::vector<KernelProperties> kernel_properties(double reference_h_factor) {
  std::vector<KernelProperties> out;
  add_dimension<1>(out, reference_h_factor);
  add_dimension<2>(out, reference_h_factor);
  add_dimension<3>(out, reference_h_factor);
  return out;
}

std::string kernel_properties_csv(const std::vector<KernelProperties>& ps) {
  std::ostringstream o;
  o << "kernel,dimension,integral,sigma_over_h,support_over_h,equal_sigma_h_factor,lattice_neighbours\n";
  o.precision(6);
  for (const auto& p : ps)
    o << kernel_info(p.kernel).name << ',' << p.dimension << ',' << p.integral << ',' << p.sigma_over_h << ','
      << p.support << ',' << p.equal_sigma_h << ',' << p.neighbours << '\n';
  return o.str();
}

}  // namespace sphark::bench
