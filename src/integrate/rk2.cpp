// The paper's second-order Runge–Kutta (13)–(21): a predictor–corrector midpoint scheme on
// the whole state (r, u, ρ, E),
//   y*      = y^n + (Δt/2) f(t^n, y^n)           half step with the derivatives at t^n
//   y^{n+1} = y^n + Δt f(t^n + Δt/2, y*)          full step with the derivatives at *
// so r^{n+1} = r^n + Δt u^{n+1/2}: the explicit midpoint tableau c = [0, ½], a21 = ½, b = [0, 1].
// Δt is the CFL step (22)–(24) of the state at t^n, known from the first evaluation:
// exactly 2 Rhs evaluations per step.
#include <nvector/nvector_serial.h>

#include "sphark/integrate/integrator.hpp"
#include "sphark/timestep.hpp"
#include "vector_ops.hpp"

namespace sphark {
namespace {

class Rk2 final : public Integrator {
 public:
  Rk2(const IntegratorSettings& s, OdeSystem& system, std::span<const double> y0, double t0)
      : Integrator(system, y0, t0), courant_(s.courant) {
    const auto n = N_VGetLength(y_);
    f0_ = N_VNew_Serial(n, ctx_);
    f1_ = N_VNew_Serial(n, ctx_);
    mid_ = N_VNew_Serial(n, ctx_);
  }
  ~Rk2() override {
    N_VDestroy(f0_);
    N_VDestroy(f1_);
    N_VDestroy(mid_);
  }

  void step(double t_stop) override {
    evaluate(t_, y_, f0_);
    const double dt = step_towards(t_, t_stop, cfl_step(system_.last_limits(), courant_));
    detail::linear_sum(1.0, y_, 0.5 * dt, f0_, mid_, system_.threads());  // predictor: half step
    evaluate(t_ + 0.5 * dt, mid_, f1_);
    detail::linear_sum(1.0, y_, dt, f1_, y_, system_.threads());  // corrector: full step, midpoint derivatives
    t_ += dt;
    dt_ = dt;
    ++counters_.steps;
  }

  // A new particle set: the stage vectors follow the state's size; a one-step method keeps
  // no history, so nothing else depends on the past.
  void reinitialize(std::span<const double> y, double t) override {
    if (!replace_state(y, t)) return;
    for (N_Vector* v : {&f0_, &f1_, &mid_}) {
      N_VDestroy(*v);
      *v = N_VClone(y_);
    }
  }

  IntegratorCounters counters() const override { return counters_; }
  std::string description() const override { return "rk2 (explicit midpoint (13)-(21), K = " + std::to_string(courant_) + ")"; }

 private:
  void evaluate(double t, N_Vector y, N_Vector f) {
    const int flag = rhs(t, y, f, &system_);
    ++counters_.rhs_calls;
    if (flag != 0) {
      const auto* sys = dynamic_cast<const System*>(&system_);
      throw IntegrationError(flag > 0 ? "non-physical state" : "Rhs failed", t, counters_.steps,
                             sys ? sys->failure() : std::nullopt);
    }
    ++counters_.rhs_evaluations;
  }

  double courant_;
  N_Vector f0_ = nullptr, f1_ = nullptr, mid_ = nullptr;
  IntegratorCounters counters_;
};

}  // namespace

std::unique_ptr<Integrator> make_rk2(const IntegratorSettings& settings, OdeSystem& system,
                                     std::span<const double> y0, double t0) {
  return std::make_unique<Rk2>(settings, system, y0, t0);
}

}  // namespace sphark
