// Shared fixtures of the test suite.
#pragma once

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "sphark/hydro/system.hpp"

namespace sphark::testing {

inline std::string source_path(const std::string& rel) { return std::string(SPHARK_SOURCE_DIR) + "/" + rel; }

// A small-amplitude sound wave in a periodic 1D box [0, 1): uniform lattice of n particles,
// ρ = 1, p = 0.6, γ = 5/3 (sound speed c = 1), velocity u = A sin(2πx). Viscosity off: the
// time-stepping tests want a smooth right-hand side ((11) has a kink at u_ij·r_ij = 0).
struct SoundWave {
  PhysicsParameters params;
  ParticleConstants constants;
  std::vector<double> y0;
};

inline SoundWave sound_wave(std::size_t n, double amplitude, bool viscosity = false) {
  SoundWave w;
  w.params.dimension = 1;
  w.params.eos = EquationOfState::ideal_gas(5.0 / 3.0);
  const double dx = 1.0 / double(n);
  w.params.h = 1.3 * dx;
  w.params.viscosity.enabled = viscosity;
  w.params.wraps = {true, false, false};
  w.params.domain_min = {0.0, 0.0, 0.0};
  w.params.domain_max = {1.0, 0.0, 0.0};
  StateLayout l{1, n, 0};
  w.y0.assign(l.size(), 0.0);
  const StateView y(w.y0.data(), l);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = (double(i) + 0.5) * dx;
    y.x(i, 0) = x;
    y.u(i, 0) = amplitude * std::sin(2.0 * std::numbers::pi * x);
    y.rho(i) = 1.0;
    y.e(i) = w.params.eos.energy(1.0, 0.6);  // (10)
    w.constants.mass.push_back(dx);
    w.constants.id.push_back(static_cast<std::int64_t>(i));
  }
  return w;
}

}  // namespace sphark::testing
