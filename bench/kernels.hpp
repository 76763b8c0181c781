// `sphark bench kernels`: the kernels' measured properties (kernels/kernels.hpp), for choosing h
// per kernel: the normalisation ∫ W dV (1 by construction: a check), the standard deviation
// σ = sqrt(∫ |r|² W dV / D) in units of h, the support radius, and the h/Δx that gives each kernel
// the σ of a reference kernel at a reference h/Δx (Dehnen & Aly 2012 compare kernels at equal σ,
// their "resolution"), with the mean neighbour count of a square lattice at that h.
#pragma once

#include <string>
#include <vector>

#include "sphark/kernels/kernels.hpp"

namespace sphark::bench {

struct KernelProperties {
  KernelKind kernel;
  int dimension;
  double integral;          // ∫ W dV (quadrature, see kernels.cpp)
  double sigma_over_h;      // σ / h
  double support;           // support radius / h
  double equal_sigma_h;     // h/Δx with the reference kernel's σ
  double neighbours;        // mean neighbours (within the support) on a square lattice at that h
};

// Reference: the cubic spline at h/Δx = reference_h_factor (the paper's 1.3).
std::vector<KernelProperties> kernel_properties(double reference_h_factor = 1.3);
std::string kernel_properties_csv(const std::vector<KernelProperties>& ps);

}  // namespace sphark::bench
