// What every integrator needs of a system: ẏ = f(t, y) with SUNDIALS' return codes, the step
// limits (23)–(24) of the state the last evaluation saw, and why it refused a state. The SPH
// system (sphark/sph_system.hpp) implements it; the tests implement it for plain ODEs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "sphark/timestep.hpp"

namespace sphark {

// Why an evaluation refused a state (for the message of a failed run).
struct RhsFailure {
  double time = 0.0;
  std::int64_t particle_id = -1;  // −1: no one particle (the state as a whole)
  std::string reason;
};

class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  // ẏ = f(t, y) over raw arrays of state_size() doubles. SUNDIALS' contract: 0 success,
  // > 0 recoverable (a non-physical state: the integrator may retry with a smaller step),
  // < 0 fatal.
  virtual int evaluate(double t, const double* y, double* ydot) = 0;
  virtual std::size_t state_size() const = 0;
  // Threads the system's own loops run on (0: OpenMP's default); an integrator's vector
  // arithmetic on the state uses as many.
  virtual int threads() const { return 1; }

  // Limits (23)–(24) of the most recent successful evaluation.
  const StepLimits& last_limits() const { return limits_; }
  // Evaluations so far (each call of evaluate() that computed a derivative).
  long evaluations() const { return evaluations_; }
  // Why the most recent evaluation refused its state; cleared by a successful one.
  const std::optional<RhsFailure>& failure() const { return failure_; }

 protected:
  StepLimits limits_;
  long evaluations_ = 0;
  std::optional<RhsFailure> failure_;
};

}  // namespace sphark
