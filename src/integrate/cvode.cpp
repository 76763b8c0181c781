// CVODE Adams–Moulton (non-stiff: variable order 1–12, variable step) on the SPH Rhs, with the
// fixed-point (functional) nonlinear solver — no Jacobian, no linear solver.
//
// Step control: CVODE's own local error test (rtol, atol), capped by the CFL step (22)–(24):
// before every step CVodeSetMaxStep(K · min(Δt_1, Δt_2)) with the limits of the most recent
// successful Rhs evaluation (in an Adams step the last evaluations are corrector iterations at
// t^{n+1}, so these are the limits of ≈ y^n when the next step starts; before the first step,
// of y0). CVODE has no stability-function hook and no resize (SUNDIALS.md): the cap is the
// only way to impose the CFL limit, and a new particle set means a new CVODE memory (size
// changed) or CVodeReInit (same size).
// Counters: a step whose size equals the cap (to 1e-10 relative) counts as stability-limited,
// any other as accuracy-limited (CVODE does not report this itself).
#include <cvode/cvode.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include "sphark/integrate/integrator.hpp"
#include "sphark/rhs.hpp"
#include "sphark/timestep.hpp"

namespace sphark {
namespace {

std::string cv_flag_name(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string s = name ? name : "unknown flag " + std::to_string(flag);
  std::free(name);
  return s;
}

class Cvode final : public Integrator {
 public:
  Cvode(const IntegratorSettings& s, OdeSystem& system, std::span<const double> y0, double t0,
        std::shared_ptr<StateVectors> vectors)
      : Integrator(system, y0, t0, std::move(vectors)), settings_(s) {
    create();
  }
  ~Cvode() override { destroy(); }

  void step(double t_stop) override {
    if (!limits_current_) evaluate_current();
    const double cap = cfl_step(system_.last_limits(), settings_.courant_number);
    if (!(cap > 0.0) || !std::isfinite(cap)) throw error("CFL step is not a positive finite number", t_);
    check(CVodeSetMaxStep(mem_, cap), "CVodeSetMaxStep");
    if (t_stop != t_stop_) {
      check(CVodeSetStopTime(mem_, t_stop), "CVodeSetStopTime");
      t_stop_ = t_stop;
    }
    const double t_before = t_;
    double tret = t_;
    last_error_.clear();
    const int flag = CVode(mem_, t_stop, y_.get(), &tret, CV_ONE_STEP);
    if (flag < 0)
      throw error("CVODE failed: " + cv_flag_name(flag) + (last_error_.empty() ? "" : " (" + last_error_ + ")"), t_);
    t_ = tret;
    dt_ = t_ - t_before;
    double h_used = 0.0;
    CVodeGetLastStep(mem_, &h_used);
    // The last step before t_stop may be cut short: count it by the cap it was under.
    if (h_used >= cap * (1.0 - 1e-10) || t_ == t_stop) ++stability_limited_;
    else ++accuracy_limited_;
  }

  void reinitialize(std::span<const double> y, double t) override {
    const IntegratorCounters before = counters();
    if (replace_state(y, t)) {
      // No resize in CVODE: a new memory on vectors of the new size.
      destroy();
      create();
      offset_.steps = before.steps;
      offset_.rejected = before.rejected;
      offset_.rhs_calls = before.rhs_calls;
    } else {
      check(CVodeReInit(mem_, t_, y_.get()), "CVodeReInit");  // counters restart at zero
      offset_.steps = before.steps;
      offset_.rejected = before.rejected;
      offset_.rhs_calls = before.rhs_calls;
    }
    t_stop_ = std::numeric_limits<double>::quiet_NaN();
    limits_current_ = false;
  }

  IntegratorCounters counters() const override {
    IntegratorCounters c = offset_;
    long v = 0;
    CVodeGetNumSteps(mem_, &v);
    c.steps += v;
    long etf = 0, ncf = 0;
    CVodeGetNumErrTestFails(mem_, &etf);
    CVodeGetNumNonlinSolvConvFails(mem_, &ncf);
    c.rejected += etf + ncf;
    CVodeGetNumRhsEvals(mem_, &v);
    c.rhs_calls += v + extra_calls_;
    c.rhs_evaluations = evaluations_;
    c.stability_limited = stability_limited_;
    c.accuracy_limited = accuracy_limited_;
    return c;
  }

  std::string description() const override {
    return "cvode adams (fixed-point) rtol=" + integrator_setting(settings_.rtol) + " atol=" + integrator_setting(settings_.atol) +
           " K=" + integrator_setting(settings_.courant_number);
  }

 private:
  void create() {
    mem_ = CVodeCreate(CV_ADAMS, vectors_->context());
    if (!mem_) throw std::runtime_error("CVodeCreate failed");
    check(CVodeSetErrHandlerFn(mem_, &Cvode::error_handler, this), "CVodeSetErrHandlerFn");
    check(CVodeInit(mem_, &Cvode::callback, t_, y_.get()), "CVodeInit");
    check(CVodeSetUserData(mem_, this), "CVodeSetUserData");
    // CVODE's weights w = 1/(rtol |y| + atol), computed in one pass instead of its four
    // (bitwise the same: integrate/vectors.hpp).
    check(CVodeWFtolerances(mem_, &Cvode::weights), "CVodeWFtolerances");
    nls_ = SUNNonlinSol_FixedPoint(y_.get(), 0, vectors_->context());
    if (!nls_) throw std::runtime_error("SUNNonlinSol_FixedPoint failed");
    check(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver");
    check(CVodeSetMaxNumSteps(mem_, std::max(1L, settings_.max_steps)), "CVodeSetMaxNumSteps");
    // The "t + h = t" warning is CVODE's way of saying the step collapsed; report, not print.
    check(CVodeSetMaxHnilWarns(mem_, -1), "CVodeSetMaxHnilWarns");
    t_stop_ = std::numeric_limits<double>::quiet_NaN();
    limits_current_ = false;
  }

  void destroy() {
    if (mem_) CVodeFree(&mem_);
    if (nls_) SUNNonlinSolFree(nls_);
    mem_ = nullptr;
    nls_ = nullptr;
  }

  static int weights(N_Vector y, N_Vector ewt, void* self_ptr) {
    const auto* self = static_cast<Cvode*>(self_ptr);
    return error_weights(y, self->settings_.rtol, self->settings_.atol, ewt) ? 0 : -1;
  }

  static int callback(sunrealtype t, N_Vector y, N_Vector ydot, void* self_ptr) {
    auto* self = static_cast<Cvode*>(self_ptr);
    const int flag = rhs(t, y, ydot, &self->system_);
    if (flag == 0) {
      ++self->evaluations_;
      self->limits_current_ = true;
    }
    return flag;
  }

  // f(t_, y_) once, for the CFL cap of the first step after (re)initialisation.
  void evaluate_current() {
    const Vector f = make_vector();
    const int flag = rhs(t_, y_.get(), f.get(), &system_);
    ++extra_calls_;
    if (flag != 0) throw error(flag > 0 ? "non-physical state" : "Rhs failed", t_);
    ++evaluations_;
    limits_current_ = true;
  }

  static void error_handler(int, const char*, const char*, char* msg, void* self_ptr) {
    static_cast<Cvode*>(self_ptr)->last_error_ = msg ? msg : "";
  }

  void check(int flag, const char* what) const {
    if (flag != CV_SUCCESS) throw std::runtime_error(std::string(what) + " failed: " + cv_flag_name(flag));
  }

  IntegratorSettings settings_;
  void* mem_ = nullptr;
  SUNNonlinearSolver nls_ = nullptr;
  double t_stop_ = std::numeric_limits<double>::quiet_NaN();
  bool limits_current_ = false;
  long evaluations_ = 0, extra_calls_ = 0;
  long stability_limited_ = 0, accuracy_limited_ = 0;
  IntegratorCounters offset_;  // counts of earlier CVODE memories / before CVodeReInit
  std::string last_error_;
};

}  // namespace

std::unique_ptr<Integrator> make_cvode(const IntegratorSettings& settings, OdeSystem& system,
                                       std::span<const double> y0, double t0, std::shared_ptr<StateVectors> vectors) {
  return std::make_unique<Cvode>(settings, system, y0, t0, std::move(vectors));
}

}  // namespace sphark
