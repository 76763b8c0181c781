// ARKODE ERKStep on the SPH Rhs, in two modes.
//
// Fixed: before every step the CFL step (22)–(24) of the state y^n is computed and set with
//   ERKStepSetFixedStep. The limits need f(t^n, y^n), which is also the method's first
//   stage. Either ERKStep already evaluated it at the end of the previous step (it does so
//   for some tables once the post-process function is set: the limits are then current),
//   or we evaluate it and a one-entry cache (keyed on t and the bytes of y) hands the
//   derivative to ERKStep's first stage call. Either way the CFL step adds no evaluation.
// Adaptive: embedded error control (rtol, atol) with the CFL step as the explicit stability
//   limit (ERKStepSetStabilityFn). The limit is taken from the Rhs evaluations of the step
//   just attempted (the smallest CFL step among its stages; for first-same-as-last tables the
//   last stage is the new state itself), so it costs no evaluation either.
//
// What a step costs outside the Rhs (measured: ARKODE fixed midpoint made 11 passes over the
// state per step, rk2 2): in fixed mode the error weights are set once (ERKStep's own fixed-step
// weight function writes the constant SMALL_REAL into them every step, and nothing reads them but
// its "too much accuracy" test, whose outcome a constant decides the same way), the interpolation
// module keeps one state (Lagrange of degree 0: a copy per step; Hermite copies y and f — no
// output is interpolated: every step ends on the output time or before it); the step writes into
// a spare vector that becomes the state on success (no copy of the state to restore after a
// failure), and the post-step evaluation is recognised without a copy of its input (below).
//
// SUNDIALS 6.4 defect (issue #311, fixed in 6.7.0): ERKStep treats every table whose last
// stage time is 1 as first-same-as-last and reuses a stale derivative as the next first
// stage (Heun–Euler, ARK*_ERK, Sayfy–Aburub, Verner, Fehlberg-13). Registering a no-op
// post-process step function makes ERKStep evaluate the first stage properly.
#include <cstdio>  // arkode_butcher.h uses FILE without including it

#include <arkode/arkode_butcher_erk.h>
#include <arkode/arkode_erkstep.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "sphark/integrate/integrator.hpp"
#include "sphark/rhs.hpp"
#include "sphark/timestep.hpp"

namespace sphark {

const std::vector<std::string>& erk_table_names() {
  static const std::vector<std::string> names = {
      "midpoint",
      "ARKODE_HEUN_EULER_2_1_2",
      "ARKODE_BOGACKI_SHAMPINE_4_2_3",
      "ARKODE_ARK324L2SA_ERK_4_2_3",
      "ARKODE_ZONNEVELD_5_3_4",
      "ARKODE_ARK436L2SA_ERK_6_3_4",
      "ARKODE_SAYFY_ABURUB_6_3_4",
      "ARKODE_CASH_KARP_6_4_5",
      "ARKODE_FEHLBERG_6_4_5",
      "ARKODE_DORMAND_PRINCE_7_4_5",
      "ARKODE_ARK548L2SA_ERK_8_4_5",
      "ARKODE_VERNER_8_5_6",
      "ARKODE_FEHLBERG_13_7_8",
      "ARKODE_KNOTH_WOLKE_3_3",
      "ARKODE_ARK437L2SA_ERK_7_3_4",
      "ARKODE_ARK548L2SAb_ERK_8_4_5",
  };
  return names;
}

namespace {

// ERKStepGetReturnFlagName allocates its answer.
std::string flag_name(int flag) {
  char* name = ERKStepGetReturnFlagName(flag);
  std::string s = name ? name : "unknown flag " + std::to_string(flag);
  std::free(name);
  return s;
}

// Explicit midpoint: c = [0, ½], a21 = ½, b = [0, 1] (SPEC (13)–(21)); no embedding, so only
// valid in fixed-step mode. SUNDIALS 6.4 has no built-in midpoint table.
ARKodeButcherTable midpoint_table() {
  const sunrealtype c[2] = {0.0, 0.5};
  const sunrealtype A[4] = {0.0, 0.0, 0.5, 0.0};
  const sunrealtype b[2] = {0.0, 1.0};
  return ARKodeButcherTable_Create(2, 2, 0, const_cast<sunrealtype*>(c), const_cast<sunrealtype*>(A),
                                   const_cast<sunrealtype*>(b), nullptr);
}

class Arkode final : public Integrator {
 public:
  Arkode(const IntegratorSettings& s, OdeSystem& system, std::span<const double> y0, double t0, ArkodeOptions opt,
         std::shared_ptr<StateVectors> vectors)
      : Integrator(system, y0, t0, std::move(vectors)), settings_(s) {
    adaptive_ = s.mode == StepMode::adaptive;
    table_name_ = s.table.empty() ? (adaptive_ ? "ARKODE_HEUN_EULER_2_1_2" : "midpoint") : s.table;
    if (adaptive_ && table_name_ == "midpoint")
      throw std::invalid_argument("integrator.table = \"midpoint\" has no embedded error estimate: use mode = \"fixed\"");

    fsal_workaround_ = opt.fsal_workaround;
    allocate();

    mem_ = ERKStepCreate(&Arkode::callback, t_, y_.get(), vectors_->context());
    if (!mem_) throw std::runtime_error("ERKStepCreate failed");
    check(ERKStepSetUserData(mem_, this), "ERKStepSetUserData");

    ARKodeButcherTable table = table_name_ == "midpoint" ? midpoint_table()
                                                         : ARKodeButcherTable_LoadERKByName(table_name_.c_str());
    if (!table) throw std::invalid_argument("unknown ERK table '" + table_name_ + "'");
    const int flag = ERKStepSetTable(mem_, table);
    ARKodeButcherTable_Free(table);
    check(flag, "ERKStepSetTable");

    if (opt.fsal_workaround) check(ERKStepSetPostprocessStepFn(mem_, &Arkode::no_op_postprocess), "ERKStepSetPostprocessStepFn");
    check(ERKStepSetMaxNumSteps(mem_, std::max(1L, s.max_steps)), "ERKStepSetMaxNumSteps");

    if (adaptive_) {
      // ERKStep's weights w = 1/(rtol |y| + atol) in one pass instead of its four (bitwise the
      // same: integrate/vectors.hpp).
      check(ERKStepWFtolerances(mem_, &Arkode::adaptive_weights), "ERKStepWFtolerances");
      check(ERKStepSetStabilityFn(mem_, &Arkode::stability, this), "ERKStepSetStabilityFn");
      check(ERKStepSetCFLFraction(mem_, cfl_fraction), "ERKStepSetCFLFraction");
      // Let the step follow the CFL limit exactly (default bounds ignore growth below 1.5×).
      check(ERKStepSetFixedStepBounds(mem_, 1.0, 1.0), "ERKStepSetFixedStepBounds");
      // The stability function does not limit the first step: start at the CFL step of y0.
      fill_cache();
      check(ERKStepSetInitStep(mem_, cfl_step(system_.last_limits(), settings_.courant_number)), "ERKStepSetInitStep");
    } else {
      check(ERKStepWFtolerances(mem_, &Arkode::fixed_weights), "ERKStepWFtolerances");
      check(ERKStepSetInterpolantType(mem_, ARK_INTERP_LAGRANGE), "ERKStepSetInterpolantType");
      check(ERKStepSetInterpolantDegree(mem_, 0), "ERKStepSetInterpolantDegree");
    }
  }

  ~Arkode() override { ERKStepFree(&mem_); }

  void step(double t_stop) override {
    if (adaptive_) {
      if (t_stop != t_stop_) {
        check(ERKStepSetStopTime(mem_, t_stop), "ERKStepSetStopTime");
        t_stop_ = t_stop;
      }
    } else {
      // f(t^n, y^n): the CFL step now, ERKStep's first stage next (unless ERKStep has
      // just evaluated it itself: then the system's last limits are those of y^n).
      if (!last_call_was_at_current_state()) fill_cache();
      const double dt = step_towards(t_, t_stop, cfl_step(system_.last_limits(), settings_.courant_number));
      check(ERKStepSetFixedStep(mem_, dt), "ERKStepSetFixedStep");
      step_end_ = t_ + dt;
    }
    const double t_before = t_;
    double tret = t_;
    // ERKStep's output vector is its stage workspace (it copies y^n back into it after most
    // failures, not after all: its h <= hmin return does not): give it the spare one, so that
    // after any failure y_ still holds the last accepted state y(t_); on success it holds y^{n+1}.
    const int flag = ERKStepEvolve(mem_, t_stop, spare_.get(), &tret, ARK_ONE_STEP);
    if (flag < 0) throw error("ARKODE ERKStep failed: " + flag_name(flag), t_);
    std::swap(y_, spare_);
    t_ = tret;
    dt_ = t_ - t_before;
  }

  // A new particle set. Size changed: ERKStepResize re-clones ERKStep's vectors from the new
  // y_ (the old y_ is destroyed by replace_state, so ERKStep must never see it again), then
  // ERKStepReset restarts from (t, y) keeping every option — in particular the first stage is
  // evaluated afresh, not taken from a derivative of the old set. Our own vectors follow the
  // size and the caches are dropped. Adaptive: the first step is again the CFL step of y.
  void reinitialize(std::span<const double> y, double t) override {
    const IntegratorCounters before = counters();
    if (replace_state(y, t)) {
      check(ERKStepResize(mem_, y_.get(), 1.0, t_, nullptr, nullptr), "ERKStepResize");
      allocate();  // every vector of the state's size
    }
    check(ERKStepReset(mem_, t_, y_.get()), "ERKStepReset");
    // ERKStepReset clears the stop time (arkInit): set it again at the next step, or an
    // adaptive step would run past the output time.
    t_stop_ = std::numeric_limits<double>::quiet_NaN();
    cache_valid_ = false;
    last_t_valid_ = false;
    min_cfl_since_ = std::numeric_limits<double>::infinity();
    if (adaptive_) {
      fill_cache();
      check(ERKStepSetInitStep(mem_, cfl_step(system_.last_limits(), settings_.courant_number)), "ERKStepSetInitStep");
    }
    // ERKStep's counters may restart with the reset: keep ours cumulative.
    const IntegratorCounters after = counters();
    offset_.steps += before.steps - after.steps;
    offset_.rejected += before.rejected - after.rejected;
    offset_.rhs_calls += before.rhs_calls - after.rhs_calls;
    offset_.stability_limited += before.stability_limited - after.stability_limited;
    offset_.accuracy_limited += before.accuracy_limited - after.accuracy_limited;
  }

  IntegratorCounters counters() const override {
    IntegratorCounters c = raw_counters();
    c.steps += offset_.steps;
    c.rejected += offset_.rejected;
    c.rhs_calls += offset_.rhs_calls;
    c.stability_limited += offset_.stability_limited;
    c.accuracy_limited += offset_.accuracy_limited;
    return c;
  }

 private:
  IntegratorCounters raw_counters() const {
    IntegratorCounters c;
    long v = 0;
    ERKStepGetNumSteps(mem_, &v);
    c.steps = v;
    long attempts = 0;
    ERKStepGetNumStepAttempts(mem_, &attempts);
    c.rejected = attempts - c.steps;
    ERKStepGetNumRhsEvals(mem_, &v);
    c.rhs_calls = v;
    c.rhs_evaluations = evaluations_;
    if (adaptive_) {
      ERKStepGetNumExpSteps(mem_, &v);
      c.stability_limited = v;
      ERKStepGetNumAccSteps(mem_, &v);
      c.accuracy_limited = v;
    }
    return c;
  }

 public:
  std::string description() const override {
    return "arkode " + std::string(adaptive_ ? "adaptive" : "fixed") + " " + table_name_ +
           (adaptive_ ? " rtol=" + integrator_setting(settings_.rtol) + " atol=" + integrator_setting(settings_.atol) : "") +
           " K=" + integrator_setting(settings_.courant_number);
  }

 private:
  static constexpr double cfl_fraction = 0.5;

  static int callback(sunrealtype t, N_Vector y, N_Vector ydot, void* self_ptr) {
    auto* self = static_cast<Arkode*>(self_ptr);
    if (self->cache_valid_ && t == self->cache_t_ &&
        std::memcmp(vector_data(y), vector_data(self->cache_y_.get()), sizeof(double) * local_length(y)) == 0) {
      // Kept valid: ERKStep's set-up at the first step asks for f(t0, y0) twice.
      N_VScale(1.0, self->cache_f_.get(), ydot);
      return 0;
    }
    return self->evaluate(t, y, ydot);
  }

  int evaluate(double t, N_Vector y, N_Vector ydot) {
    const int flag = rhs(t, y, ydot, &system_);
    last_t_valid_ = false;
    if (flag == 0) {
      ++evaluations_;
      min_cfl_since_ = std::min(min_cfl_since_, system_.last_limits().min());
      // Only a call at the end time of the step can be the evaluation at y^{n+1} (fixed mode,
      // see top). With the post-process function set ERKStep's last call of every step is
      // f(t^{n+1}, y^{n+1}) on its output vector, which it then leaves alone: that vector and
      // the time recognise it. Without it the last call at that time may be a stage (tables
      // with c = 1) on the same vector: keep a copy of the input and compare the bytes.
      if (!adaptive_ && t == step_end_) {
        if (fsal_workaround_) last_y_input_ = y;
        else N_VScale(1.0, y, last_y_.get());
        last_t_ = t;
        last_t_valid_ = true;
      }
    }
    return flag;
  }

  bool last_call_was_at_current_state() const {
    if (!last_t_valid_ || last_t_ != t_) return false;
    if (fsal_workaround_) return last_y_input_ == y_.get();
    return std::memcmp(vector_data(last_y_.get()), vector_data(y_.get()), sizeof(double) * local_length(y_.get())) == 0;
  }

  // Evaluate f(t_, y_) into the cache (the CFL limits of y_ are then the system's last ones).
  void fill_cache() {
    N_VScale(1.0, y_.get(), cache_y_.get());
    const int flag = evaluate(t_, cache_y_.get(), cache_f_.get());
    if (flag != 0) throw error(flag > 0 ? "non-physical state" : "Rhs failed", t_);
    cache_t_ = t_;
    cache_valid_ = true;
  }

  // ERKStep's explicit stability limit: the CFL step of the attempt just made (see top).
  // ERKStep takes cfl_fraction × h_stab, so report h_stab = K Δt_CFL / cfl_fraction.
  static int stability(N_Vector, sunrealtype, sunrealtype* h_stab, void* self_ptr) {
    auto* self = static_cast<Arkode*>(self_ptr);
    const double dt = self->min_cfl_since_;
    self->min_cfl_since_ = std::numeric_limits<double>::infinity();
    *h_stab = std::isfinite(dt) ? self->settings_.courant_number * dt / cfl_fraction : 0.0;  // ≤ 0: no limit
    return 0;
  }

  static int no_op_postprocess(sunrealtype, N_Vector, void*) { return 0; }

  static int adaptive_weights(N_Vector y, N_Vector ewt, void* self_ptr) {
    const auto* self = static_cast<Arkode*>(self_ptr);
    return error_weights(y, self->settings_.rtol, self->settings_.atol, ewt) ? 0 : -1;
  }

  // Fixed mode's error weights: ERKStep's own constant (SMALL_REAL = DBL_MIN), written once per
  // weight vector (ERKStep has one; a resize makes a new one).
  static int fixed_weights(N_Vector, N_Vector ewt, void* self_ptr) {
    auto* self = static_cast<Arkode*>(self_ptr);
    if (self->weights_set_ != ewt) {
      N_VConst(DBL_MIN, ewt);
      self->weights_set_ = ewt;
    }
    return 0;
  }

  void allocate() {
    cache_y_ = make_vector();
    cache_f_ = make_vector();
    if (!fsal_workaround_) last_y_ = make_vector();
    spare_ = make_vector();
    last_y_input_ = nullptr;
    weights_set_ = nullptr;
  }

  void check(int flag, const char* what) const {
    if (flag != ARK_SUCCESS)
      throw std::runtime_error(std::string(what) + " failed: " + flag_name(flag));
  }

  IntegratorSettings settings_;
  bool adaptive_ = false;
  std::string table_name_;
  void* mem_ = nullptr;
  Vector cache_y_, cache_f_;
  double cache_t_ = 0.0;
  bool cache_valid_ = false;
  bool fsal_workaround_ = true;
  Vector last_y_;                  // without the workaround: input of the last evaluation at t == step_end_
  N_Vector last_y_input_ = nullptr;  // with it: the vector that evaluation read
  N_Vector weights_set_ = nullptr;   // the error-weight vector fixed_weights has set
  Vector spare_;                   // ERKStep's output vector for the step in progress
  double last_t_ = 0.0;
  bool last_t_valid_ = false;
  double step_end_ = std::numeric_limits<double>::quiet_NaN();
  double t_stop_ = std::numeric_limits<double>::quiet_NaN();
  double min_cfl_since_ = std::numeric_limits<double>::infinity();
  long evaluations_ = 0;
  IntegratorCounters offset_;  // counts of ERKStep before resets (reinitialize)
};

}  // namespace

std::unique_ptr<Integrator> make_arkode(const IntegratorSettings& settings, OdeSystem& system,
                                        std::span<const double> y0, double t0, ArkodeOptions options,
                                        std::shared_ptr<StateVectors> vectors) {
  return std::make_unique<Arkode>(settings, system, y0, t0, options, std::move(vectors));
}

}  // namespace sphark
