// The simulation loop (include/sphark/simulation.hpp).
#include "sphark/simulation.hpp"

#include <iomanip>
#include <sstream>

#include "sphark/boundary/registry.hpp"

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

namespace {

// What a run on more than one rank cannot take yet (issue 13), as the case says it; "" if none.
std::string decomposition_refusal(const Scene& scene) {
  if (scene.scheme.modern())
    return "sph.scheme: runs on more than one rank take the paper's scheme only so far (issue 13); run the modern "
           "scheme on one rank (without mpirun, or mpirun -np 1) with --threads";
  return "";
}

}  // namespace

Simulation::Simulation(const Scene& scene, int threads, std::optional<StartPoint> start, parallel::Communicator comm)
    : scene_(scene) {
  if (comm.size() > 1)
    if (const std::string why = decomposition_refusal(scene_); !why.empty()) throw CaseError(scene_.name + ": " + why);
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
  // On several ranks each made the whole set-up, or read the whole restart state (the same on
  // every rank), and keeps its share: a file of any number of ranks restarts on any number.
  const std::vector<double>& whole = start ? start->state : ic_.state;
  const std::vector<double> y0 = comm.size() > 1 ? system_->distribute(comm, whole) : whole;
  integrator_ = make_integrator(scene_.integrator, *system_, y0, start_time_, vectors_);
  // The integrator holds the state now: the set-up's copy (whole, on every rank) goes.
  ic_.state = std::vector<double>();
  ic_.constants = ParticleConstants{};
}

Totals Simulation::totals() const {
  Totals t = sphark::totals(*system_, state());
  if (system_->distributed()) {
    double v[5] = {t.mass, t.momentum[0], t.momentum[1], t.momentum[2], t.energy};
    vectors_->communicator().sum(v);
    t = Totals{v[0], {v[1], v[2], v[3]}, v[4]};
  }
  return t;
}

std::size_t Simulation::gas_count() const {
  const auto n = static_cast<long long>(system_->gas_count());
  return system_->distributed() ? static_cast<std::size_t>(vectors_->communicator().sum(n)) : system_->gas_count();
}

const parallel::Communicator& Simulation::communicator() const { return vectors_->communicator(); }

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
  // On several ranks: the particles that crossed a cut go to their new rank (every rank learns
  // whether any did, and all re-initialise together).
  if (system_->distributed())
    if (auto y = system_->migrate(state())) integrator_->reinitialize(*y, time());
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
