// Benchmarks: programs that measure and report (not tests), in their own target (sphark_bench,
// linked by the command, not installed). `sphark bench rhs` times the Rhs alone on perturbed
// lattices.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

#include "sphark/kernels/kernels.hpp"

namespace sphark::bench {

struct RhsCase {
  int dimension = 2;
  std::size_t n = 100000;  // target particle count (nearest lattice)
  int threads = 1;
  double h_factor = 1.3;
  KernelKind kernel = KernelKind::cubic_spline;
  bool viscosity = true;
  bool periodic = false;  // all axes periodic (the lattice fills the box)
  bool external = false;  // a uniform external acceleration (0.1 along every axis)
  int repeats = 0;        // 0: enough for ~1 s of timing, at least 5
  bool modern = false;    // sph.scheme = "modern" (every part on), else the paper's scheme
  std::string label = "default";  // the feature set, for `--features` ("lean", "+viscosity", …)
};

struct RhsResult {
  RhsCase config;
  std::size_t particles = 0;
  // Ordered pairs i←j with r < 2h, j ≠ i, per particle. The Rhs evaluates each unordered
  // pair once and applies it to both particles: that counts as 2 ordered interactions.
  double mean_neighbours = 0.0;
  double median_seconds = 0.0;      // one evaluation
  double ns_per_particle = 0.0;
  double pairs_per_second = 0.0;    // total; per core = this / threads
  double build_fraction = 0.0;      // neighbour build + gather, of the Rhs time
  double pair_fraction = 0.0;       // pair loop, of the Rhs time
  double scatter_fraction = 0.0;    // scatter, external forces and step limits (the rest: the state check)
  // Bytes per particle: peak resident memory during this case (VmHWM, reset at its start
  // where the kernel allows) minus the resident memory before it (the program itself).
  double peak_rss_per_particle = 0.0;
  double relative_to_lean = 0.0;    // median time / the lean case's (`--features`), else 0
  int repeats = 0;
};

// Perturbed lattice: positions jittered by ±10% of the spacing, velocities ±0.1 (sound speed
// ~1, so about half the pairs approach and the viscosity branch is taken), ρ = 1 ± 5%.
RhsResult run_rhs(const RhsCase& c);

std::string csv_header();
std::string csv_row(const RhsResult& r);
std::string json(const std::vector<RhsResult>& rs);

// Peak resident memory of this process in bytes (VmHWM), 0 if unknown.
std::size_t peak_rss_bytes();
// Resident memory now (VmRSS), 0 if unknown.
std::size_t rss_bytes();
// Resets VmHWM to the current RSS (Linux /proc/self/clear_refs); false if not possible.
bool reset_peak_rss();

}  // namespace sphark::bench
