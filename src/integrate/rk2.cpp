// The paper's second-order Runge–Kutta (13)–(21): a predictor–corrector midpoint scheme on
// the whole state (r, u, ρ, E),
//   y*      = y^n + (Δt/2) f(t^n, y^n)           half step with the derivatives at t^n
//   y^{n+1} = y^n + Δt f(t^n + Δt/2, y*)          full step with the derivatives at *
// so r^{n+1} = r^n + Δt u^{n+1/2}: the explicit midpoint tableau c = [0, ½], a21 = ½, b = [0, 1].
// Δt is the CFL step (22)–(24) of the state at t^n, known from the first evaluation:
// exactly 2 Rhs evaluations per step.
#include "sphark/integrate/integrator.hpp"
#include "sphark/rhs.hpp"
#include "sphark/timestep.hpp"

namespace sphark {
namespace {

class Rk2 final : public Integrator {
 public:
  Rk2(const IntegratorSettings& s, OdeSystem& system, std::span<const double> y0, double t0,
      std::shared_ptr<StateVectors> vectors)
      : Integrator(system, y0, t0, std::move(vectors)), courant_number_(s.courant_number) {
    allocate();
  }

  void step(double t_stop) override {
    evaluate(t_, y_.get(), f0_.get());
    const double dt = step_towards(t_, t_stop, cfl_step(system_.last_limits(), courant_number_));
    N_VLinearSum(1.0, y_.get(), 0.5 * dt, f0_.get(), mid_.get());  // predictor: half step
    evaluate(t_ + 0.5 * dt, mid_.get(), f1_.get());
    N_VLinearSum(1.0, y_.get(), dt, f1_.get(), y_.get());  // corrector: full step, midpoint derivatives
    t_ += dt;
    dt_ = dt;
    ++counters_.steps;
  }

  // A new particle set: the stage vectors follow the state's size; a one-step method keeps
  // no history, so nothing else depends on the past.
  void reinitialize(std::span<const double> y, double t) override {
    if (replace_state(y, t)) allocate();
  }

  IntegratorCounters counters() const override { return counters_; }
  std::string description() const override {
    return "rk2 (explicit midpoint (13)-(21), K = " + integrator_setting(courant_number_) + ")";
  }

 private:
  void allocate() {
    f0_ = make_vector();
    f1_ = make_vector();
    mid_ = make_vector();
  }

  void evaluate(double t, N_Vector y, N_Vector f) {
    const int flag = rhs(t, y, f, &system_);
    ++counters_.rhs_calls;
    if (flag != 0) throw error(flag > 0 ? "non-physical state" : "Rhs failed", t);
    ++counters_.rhs_evaluations;
  }

  double courant_number_;
  Vector f0_, f1_, mid_;
  IntegratorCounters counters_;
};

}  // namespace

std::unique_ptr<Integrator> make_rk2(const IntegratorSettings& settings, OdeSystem& system,
                                     std::span<const double> y0, double t0, std::shared_ptr<StateVectors> vectors) {
  return std::make_unique<Rk2>(settings, system, y0, t0, std::move(vectors));
}

}  // namespace sphark
