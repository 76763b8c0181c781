// The equation of state: the one place that turns density and specific internal energy into
// pressure and sound speed (SPEC (10)), for the Rhs, the set-up, the boundaries, the output
// and the analysis alike.
//
//   ideal gas   p = (γ − 1) ρ E   (10),   c = sqrt(γ p / ρ)     (the paper's, the default)
//   isothermal  p = c_s² ρ,               c = c_s               ([eos] kind = "isothermal")
//
// With the isothermal equation E still evolves by (8) (the work done on the gas, which an
// isothermal gas radiates away), but the pressure no longer depends on it. Units: those of
// the case (ρ, p, E and c² consistent; no constants are built in).
#pragma once

#include <cmath>
#include <string_view>

namespace sphark {

struct EquationOfState {
  enum class Kind { ideal_gas, isothermal };
  Kind kind = Kind::ideal_gas;
  double gamma = 5.0 / 3.0;  // ratio of specific heats (ideal gas; also E of the set-up)
  double sound_speed = 0.0;  // c_s (isothermal)

  static EquationOfState ideal_gas(double gamma) { return {Kind::ideal_gas, gamma, 0.0}; }
  static EquationOfState isothermal(double gamma, double c_s) { return {Kind::isothermal, gamma, c_s}; }

  bool isothermal_gas() const { return kind == Kind::isothermal; }

  // p(ρ, E). The ideal-gas form is written (γ − 1) ρ E, the product the Rhs has always used
  // (results are bitwise those of earlier releases).
  double pressure(double rho, double e) const {
    return kind == Kind::ideal_gas ? (gamma - 1.0) * rho * e : sound_speed * sound_speed * rho;
  }
  // c(ρ, p) of a pressure this equation gave.
  double sound_speed_of(double rho, double p) const {
    return kind == Kind::ideal_gas ? std::sqrt(gamma * p / rho) : sound_speed;
  }
  // c² (the ideal gas: γ p / ρ, without the square root).
  double sound_speed_squared(double rho, double p) const {
    return kind == Kind::ideal_gas ? gamma * p / rho : sound_speed * sound_speed;
  }
  // The specific internal energy of a gas given by ρ and p (set-up: regions, walls, inflow):
  // E = p / ((γ − 1) ρ), inverting (10). For the isothermal equation the same formula gives
  // the E the gas starts with (it does not enter the pressure).
  double energy(double rho, double p) const { return p / ((gamma - 1.0) * rho); }
};

// Names of the [eos] kinds as the case file spells them.
inline std::string_view eos_kind_name(EquationOfState::Kind k) {
  return k == EquationOfState::Kind::ideal_gas ? "ideal_gas" : "isothermal";
}

}  // namespace sphark
