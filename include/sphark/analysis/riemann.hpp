// Exact solution of the Riemann problem for the 1D Euler equations of an ideal gas, any γ > 1
// (Toro, "Riemann Solvers and Numerical Methods for Fluid Dynamics", 3rd ed., ch. 4, vacuum
// cases §4.6), and L1 error norms of a particle solution against it (SPEC §3).
#pragma once

#include <cstddef>
#include <limits>
#include <span>

namespace sphark::analysis {

// A 1D primitive state. Density 0 is vacuum (its pressure must then be 0 too).
struct PrimitiveState {
  double density;
  double velocity;
  double pressure;
};

enum class WaveKind { shock, rarefaction };

// The complete self-similar solution. Conventions:
// - Shock: *_head_speed == *_tail_speed == the shock speed.
// - Vacuum (vacuum_generated): p_star, rho_star_left, rho_star_right are 0 (the vacuum's own
//   state); u_star and contact_speed are NaN (there is no contact). The vacuum occupies
//   left_tail_speed < ξ < right_tail_speed; a tail next to a vacuum is the vacuum front,
//   e.g. left_tail_speed = u_L + 2c_L/(γ−1). A side whose initial state is itself vacuum has
//   no wave: its kind reads rarefaction and its head/tail speeds are NaN.
struct RiemannSolution {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();

  double gamma = nan;
  PrimitiveState left{nan, nan, nan}, right{nan, nan, nan};  // initial states
  // True if the data create a vacuum (pressure positivity condition (4.40) violated), or
  // either initial state is vacuum (density 0); left_vacuum / right_vacuum tell which.
  bool vacuum_generated = false;
  bool left_vacuum = false, right_vacuum = false;  // initial state is vacuum
  double p_star = nan, u_star = nan;  // star region (see above for vacuum)
  double rho_star_left = nan, rho_star_right = nan;
  WaveKind left_wave = WaveKind::rarefaction, right_wave = WaveKind::rarefaction;
  double left_head_speed = nan, left_tail_speed = nan;
  double right_head_speed = nan, right_tail_speed = nan;
  double contact_speed = nan;

  // Exact state at the similarity variable ξ = (x − x0)/t. Vacuum: density 0, pressure 0 and
  // velocity 0. NaN ξ gives a NaN state. Exactly on a shock: the unshocked state; exactly on
  // the contact: the left star state.
  PrimitiveState sample(double xi) const;
};

// Solves the Riemann problem of `left` (x < x0) against `right` (x > x0). Newton–Raphson on
// the pressure function (in the variable ln p, globally convergent) to a relative change of
// 1e-14; a p* below the smallest normal double is returned as that.
// Throws std::invalid_argument (naming the value) for γ <= 1, a negative or non-finite
// density, pressure or velocity, or a vacuum state (density 0) with non-zero pressure.
RiemannSolution solve_riemann(const PrimitiveState& left, const PrimitiveState& right,
                              double gamma);

// L1 errors: mean of |q_i − q_exact(x_i, t)| over the particles with
// window_min <= x_i <= window_max, for the exact solution `sol` with its discontinuity at x0
// at time t >= 0 (t = 0: the initial data, x_i == x0 counts as the right state). velocity is
// the component along x. No particle in the window: count 0 and NaN errors.
// Throws std::invalid_argument if the spans differ in length or t is negative or not finite.
struct L1Errors {
  double density, pressure, velocity;
  std::size_t count;
};
L1Errors l1_errors(const RiemannSolution& sol, double x0, double t,
                   std::span<const double> x, std::span<const double> density,
                   std::span<const double> pressure, std::span<const double> velocity,
                   double window_min, double window_max);

}  // namespace sphark::analysis
