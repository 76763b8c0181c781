// The CFL-limited time step (22)–(24), shared by every integrator.
//
//   (22) Δt = K · min(Δt_1, Δt_2),   K the Courant number (integrator.courant)
//   (23) Δt_1 = min_i sqrt(h / |a_i|)                              force criterion
//   (24) Δt_2 = min_i h / (c_i + 1.2 (α c_i + β max_j |μ_ij|))     Courant–viscous criterion
//
// Every Rhs evaluation records Δt_1 and Δt_2 of the state it saw (StepLimits), so a CFL step
// never costs an extra evaluation.
#pragma once

#include <limits>

namespace sphark {

// Δt_1 (23) and Δt_2 (24) of one state, before the Courant number; infinite when no particle
// limits the step.
struct StepLimits {
  double force_dt = std::numeric_limits<double>::infinity();   // Δt_1 (23)
  double signal_dt = std::numeric_limits<double>::infinity();  // Δt_2 (24)
  double min() const { return force_dt < signal_dt ? force_dt : signal_dt; }
};

// (22): Δt = K · min(Δt_1, Δt_2).
inline double cfl_step(const StepLimits& limits, double courant_number) { return courant_number * limits.min(); }

// The step actually taken: the CFL step, cut so that the run lands exactly on t_stop.
inline double step_towards(double t, double t_stop, double dt) { return t + dt >= t_stop ? t_stop - t : dt; }

}  // namespace sphark
