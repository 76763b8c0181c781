// External accelerations added to du/dt (9) after the pair loop; present only when the case
// asks for them (a scene without one runs a loop without this code: see rhs.cpp).
//   uniform:  a = g (a constant vector)
//   halo:     the quasi-isothermal dark halo of SPEC §2.5 (27):
//             ρ_h(r) = ρ_h0 / (1 + (r/a)²),  M(r) = 4π ρ_h0 a² (r − a arctan(r/a)),
//             a = −G M(r)/r² r̂ about `centre` (r the distance in the simulated dimensions:
//             a 2D disk lies in the halo's mid-plane).
#pragma once

#include <array>
#include <cmath>
#include <numbers>

namespace sphark {

struct HaloPotential {
  double rho0 = 0.0;  // central density ρ_h0
  double a = 1.0;     // core radius
  double G = 1.0;     // gravitational constant
  std::array<double, 3> centre{0.0, 0.0, 0.0};

  // −G M(r)/r³: multiply by (x − centre) to get the acceleration. Finite at r → 0 (M ~ r³).
  double acceleration_over_r(double r) const {
    const double s = r / a;
    // M(r)/r³ = 4π ρ0 a² (r − a atan(r/a))/r³; for small s the series
    // 4π ρ0 (1/3 − s²/5 + s⁴/7 − s⁶/9 + s⁸/11) avoids the cancellation in s − atan(s)
    // (at s = 0.05 both forms agree to ~1e-13; the series' truncation is s¹⁰/13).
    const double s2 = s * s;
    const double m_over_r3 =
        s < 0.05 ? 4.0 * std::numbers::pi * rho0 * (1.0 / 3.0 - s2 * (1.0 / 5.0 - s2 * (1.0 / 7.0 - s2 * (1.0 / 9.0 - s2 / 11.0))))
                 : 4.0 * std::numbers::pi * rho0 * a * a * (r - a * std::atan(s)) / (r * r * r);
    return -G * m_over_r3;
  }
  // Enclosed mass M(r) = 4π ρ0 a² (r − a arctan(r/a)) (27).
  double mass(double r) const { return -acceleration_over_r(r) * r * r * r / G; }
  // Φ_h(r) = 4π G ρ0 a² [½ ln(1 + r²/a²) + (a/r) arctan(r/a)] (27), Φ_h(0) = 4π G ρ0 a²;
  // −dΦ_h/dr = −G M(r)/r² is the acceleration above.
  double potential(double r) const {
    const double s = r / a;
    const double bracket = 0.5 * std::log1p(s * s) + (s > 0.0 ? std::atan(s) / s : 1.0);
    return 4.0 * std::numbers::pi * G * rho0 * a * a * bracket;
  }
  // Circular speed² = r dΦ/dr = G M(r)/r.
  double circular_speed_squared(double r) const { return -acceleration_over_r(r) * r * r; }
};

struct ExternalForce {
  bool uniform_enabled = false;
  std::array<double, 3> uniform{0.0, 0.0, 0.0};
  bool halo_enabled = false;
  HaloPotential halo;

  bool any() const { return uniform_enabled || halo_enabled; }

  // Adds the external acceleration at position x (D components) to a.
  template <int D>
  void add(const double* x, double* acc) const {
    if (uniform_enabled)
      for (int d = 0; d < D; ++d) acc[d] += uniform[d];
    if (halo_enabled) {
      double r2 = 0.0, dx[D];
      for (int d = 0; d < D; ++d) {
        dx[d] = x[d] - halo.centre[d];
        r2 += dx[d] * dx[d];
      }
      const double f = halo.acceleration_over_r(std::sqrt(r2));
      for (int d = 0; d < D; ++d) acc[d] += f * dx[d];
    }
  }
};

}  // namespace sphark
