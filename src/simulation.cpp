// The simulation loop (include/sphark/simulation.hpp).
#include "sphark/simulation.hpp"

#include <iomanip>
#include <sstream>

namespace sphark {

Totals totals(const SphSystem& sys, std::span<const double> y) {
  const ConstStateView v(y.data(), sys.layout());
  const auto& m = sys.particles().mass;
  const int D = v.dimension();
  Totals t;
  for (std::size_t i = 0; i < v.count(); ++i) {
    if (!sys.is_gas(i)) continue;  // inflow and buffer particles are boundary machinery
    double u2 = 0.0;
    for (int d = 0; d < D; ++d) {
      const double u = v.u(i, d);
      t.momentum[d] += m[i] * u;
      u2 += u * u;
    }
    t.mass += m[i];
    t.energy += m[i] * (0.5 * u2 + v.e(i));
  }
  return t;
}

std::vector<double> gas_state(const SphSystem& sys, std::span<const double> y) {
  const ConstStateView v(y.data(), sys.layout());
  const int D = v.dimension();
  const StateLayout gl{D, sys.gas_count(), 0};
  std::vector<double> out(gl.size());
  const StateView g(out.data(), gl);
  std::size_t k = 0;
  for (std::size_t i = 0; i < v.count(); ++i) {
    if (!sys.is_gas(i)) continue;
    for (int d = 0; d < D; ++d) {
      g.x(k, d) = v.x(i, d);
      g.u(k, d) = v.u(i, d);
    }
    g.rho(k) = v.rho(i);
    g.e(k) = v.e(i);
    ++k;
  }
  return out;
}

std::string describe_failure(const IntegrationError& e, long step_offset) {
  std::ostringstream msg;
  msg << "integration stopped at t = " << std::setprecision(10) << e.time << ", step " << step_offset + e.step << ": "
      << e.what();
  if (e.rhs_failure) {
    msg << " (";
    if (e.rhs_failure->particle_id >= 0) msg << "particle id " << e.rhs_failure->particle_id << ": ";
    msg << e.rhs_failure->reason << " at t = " << e.rhs_failure->time << ")";
  }
  return msg.str();
}

Simulation::Simulation(const Scene& scene, int threads, std::optional<StartPoint> start, parallel::Communicator comm)
    : scene_(scene) {
  parallel::require_one_rank(comm);
  ic_ = make_initial_conditions(scene_);  // the set-up's own refusals first (plan_setup)
  start_warning_ = check_consistent_start(scene_);
  try {
    system_ = make_scene_system(scene_, ic_);
  } catch (const std::invalid_argument& e) {
    throw CaseError(scene_.name + ": " + e.what());
  }
  system_->set_threads(threads);
  vectors_ = std::make_shared<StateVectors>(threads, comm);
  if (start && start->particles) {
    try {
      system_->restore_particle_set(*start->particles);
    } catch (const std::invalid_argument& e) {
      throw CaseError(scene_.name + ": restart: " + e.what());
    }
  }
  if (start) {
    start_time_ = start->time;
    start_step_ = start->step;
    start_evaluations_ = start->rhs_evaluations;
  }
  integrator_ = make_integrator(scene_.integrator, *system_, start ? start->state : ic_.state, start_time_, vectors_);
}

Simulation::~Simulation() = default;

void Simulation::set_state(std::span<const double> y, double t) { integrator_->reinitialize(y, t); }

void Simulation::step(double t_stop) {
  if (step() >= scene_.integrator.max_steps)
    throw IntegrationError("integrator.max_steps = " + std::to_string(scene_.integrator.max_steps) + " reached", time(),
                           integrator_->counters().steps, std::nullopt);
  integrator_->step(t_stop);
  // Between steps: inflow, outflow, re-entry (a new particle set re-initialises the integrator).
  if (system_->has_particle_actions())
    if (auto y = system_->update_particle_set(time(), state())) integrator_->reinitialize(*y, time());
  for (Observer* o : observers_) o->after_step(*this);
}

void Simulation::advance_to(double t) {
  while (time() < t) step(t);
}

std::optional<std::string> Simulation::run() {
  for (Observer* o : observers_) o->at_start(*this);
  try {
    for (std::size_t k = 0; k < scene_.output.times.size(); ++k) {
      const double t_out = scene_.output.times[k];
      if (t_out <= start_time_) continue;  // before the restart point
      advance_to(t_out);
      for (Observer* o : observers_) o->at_output(*this, k);
    }
  } catch (const IntegrationError& e) {
    return describe_failure(e, start_step_);
  }
  return std::nullopt;
}

}  // namespace sphark
