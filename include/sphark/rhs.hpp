// The SPH right-hand side as SUNDIALS sees it (DESIGN.md "Rhs"): the one function every
// integrator calls,
//
//   int sphark::rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data)
//
// with user_data an OdeSystem* (a sphark::SphSystem for SPH: hydro/system.hpp). It follows
// SUNDIALS' return-code contract: 0 success, 1 (> 0, recoverable) for a non-physical state
// (ρ ≤ 0, E < 0, a non-finite value: the integrator may retry with a smaller step; the reason is
// in OdeSystem::failure()), −1 (< 0, fatal) for a vector of the wrong local length or an
// internal error. Each evaluation also records the time-step limits (23)–(24) of the state it
// saw (OdeSystem::last_limits), so a CFL step never needs an extra evaluation.
#pragma once

#include <sundials/sundials_nvector.h>
#include <sundials/sundials_types.h>

#include "sphark/hydro/system.hpp"
#include "sphark/integrate/ode_system.hpp"

namespace sphark {

// SUNDIALS-signature entry point (ARKRhsFn / CVRhsFn).
int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data);

}  // namespace sphark
