// The CFL-limited time step (22)–(24), shared by every integrator.
#pragma once

#include "sphark/rhs.hpp"

namespace sphark {

// (22): Δt = K · min(Δt_1, Δt_2), from the limits the Rhs recorded for the state at t^n.
inline double cfl_step(const StepLimits& limits, double courant) { return courant * limits.min(); }

// The step actually taken: the CFL step, cut so that the run lands exactly on t_stop.
inline double step_towards(double t, double t_stop, double dt) {
  return t + dt >= t_stop ? t_stop - t : dt;
}

}  // namespace sphark
