// Integrators behind one small interface (DESIGN.md "Integrators"): the hand-rolled RK2
// (13)–(21) and ARKODE's ERKStep, all on the same Rhs (sphark::rhs), the same CFL step
// (22)–(24) and the same output schedule.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphark/integrate/ode_system.hpp"
#include "sphark/integrate/vectors.hpp"
#include "sphark/scene.hpp"

namespace sphark {

// Work counters of a run so far.
struct IntegratorCounters {
  long steps = 0;              // accepted steps
  long rejected = 0;           // failed attempts (error test or recoverable Rhs failure)
  long rhs_calls = 0;          // calls of the Rhs the integrator made (ARKODE's nfe for ERKStep)
  long rhs_evaluations = 0;    // of those, the ones that computed a derivative (cache hits excluded)
  long stability_limited = 0;  // ARKODE adaptive: steps limited by the CFL step
  long accuracy_limited = 0;   // ARKODE adaptive: steps limited by the error test
};

// A run that cannot go on: where and why.
struct IntegrationError : std::runtime_error {
  IntegrationError(const std::string& what, double t, long at_step, std::optional<RhsFailure> cause)
      : std::runtime_error(what), time(t), step(at_step), rhs_failure(std::move(cause)) {}
  double time;
  long step;
  std::optional<RhsFailure> rhs_failure;
};

class Integrator {
 public:
  virtual ~Integrator();
  // One step from time() towards t_stop, never past it (the last step is cut to land on it).
  // Throws IntegrationError when the step cannot be taken.
  virtual void step(double t_stop) = 0;
  virtual IntegratorCounters counters() const = 0;
  virtual std::string description() const = 0;
  // The particle set changed between steps (inflow, outflow, re-entry): continue from the
  // state y at time t, whose size may differ from the current one (it must equal
  // system().state_size()). Each integrator rebuilds what depends on the size — rk2
  // reallocates its stages, ERKStep is resized (ERKStepResize) and reset, CVODE re-created
  // (size changed) or re-initialised (CVodeReInit) — and restarts its step history from (t, y);
  // the counters keep counting.
  virtual void reinitialize(std::span<const double> y, double t) = 0;

  double time() const { return t_; }
  double last_step() const { return dt_; }
  // The current state y(time()), StateLayout order.
  std::span<const double> state() const;
  const OdeSystem& system() const { return system_; }
  const StateVectors& vectors() const { return *vectors_; }

 protected:
  Integrator(OdeSystem& system, std::span<const double> y0, double t0, std::shared_ptr<StateVectors> vectors);
  // For reinitialize(): y_ holds y (a new vector when the size changed), t_ = t.
  // Returns true if the size changed. Throws std::invalid_argument if y.size() is not
  // system().state_size().
  bool replace_state(std::span<const double> y, double t);
  // A new vector of the state's current size.
  Vector make_vector() const { return vectors_->make(local_length(y_.get())); }
  // The error of a step the system refused or SUNDIALS failed, at time t.
  IntegrationError error(const std::string& what, double t) const {
    return IntegrationError(what, t, counters().steps, system_.failure());
  }
  OdeSystem& system_;
  std::shared_ptr<StateVectors> vectors_;  // the run's context and vector factory
  Vector y_;
  double t_ = 0.0;
  double dt_ = 0.0;
};

// The integrator of the scene's [integrator] settings on `system`, starting at (t0, y0), with
// the vectors (and SUNDIALS context) of `vectors` — a new StateVectors on the system's threads
// if null.
std::unique_ptr<Integrator> make_integrator(const IntegratorSettings& settings, OdeSystem& system,
                                            std::span<const double> y0, double t0 = 0.0,
                                            std::shared_ptr<StateVectors> vectors = nullptr);

// Options that exist for tests: the SUNDIALS 6.4 FSAL workaround can be switched off to
// show the defect it corrects.
struct ArkodeOptions {
  bool fsal_workaround = true;
};
std::unique_ptr<Integrator> make_arkode(const IntegratorSettings& settings, OdeSystem& system,
                                        std::span<const double> y0, double t0, ArkodeOptions options,
                                        std::shared_ptr<StateVectors> vectors = nullptr);

// CVODE Adams (non-stiff, fixed-point iteration), rtol/atol of the settings, the CFL step
// (22)–(24) as CVodeSetMaxStep before every step (src/integrate/cvode.cpp).
std::unique_ptr<Integrator> make_cvode(const IntegratorSettings& settings, OdeSystem& system,
                                       std::span<const double> y0, double t0,
                                       std::shared_ptr<StateVectors> vectors = nullptr);

// Valid ERK table names (SUNDIALS names plus "midpoint").
const std::vector<std::string>& erk_table_names();

// A setting as the integrators' names write it: %g with 6 digits (K = 0.3, rtol = 1e-10; the
// fixed 6 decimals of std::to_string printed 1e-300 and 1e-10 as 0.000000).
std::string integrator_setting(double v);

}  // namespace sphark
