#include "sphark/integrate/integrator.hpp"

#include <algorithm>
#include <cstdio>

namespace sphark {

namespace {
std::shared_ptr<StateVectors> vectors_for(const OdeSystem& system, std::shared_ptr<StateVectors> v) {
  return v ? std::move(v) : std::make_shared<StateVectors>(system.threads());
}
}  // namespace

Integrator::Integrator(OdeSystem& system, std::span<const double> y0, double t0, std::shared_ptr<StateVectors> vectors)
    : system_(system), vectors_(vectors_for(system, std::move(vectors))), t_(t0) {
  if (y0.size() != system.state_size())
    throw std::invalid_argument("initial state has " + std::to_string(y0.size()) + " values, the system " +
                                std::to_string(system.state_size()));
  y_ = vectors_->make(y0);
}

Integrator::~Integrator() = default;

bool Integrator::replace_state(std::span<const double> y, double t) {
  if (y.size() != system_.state_size())
    throw std::invalid_argument("reinitialize: the state has " + std::to_string(y.size()) + " values, the system " +
                                std::to_string(system_.state_size()));
  bool resized = local_length(y_.get()) != y.size();
  // A decomposed run changes the lengths of some ranks only, but an MPI vector is made by all
  // of them together (N_VMake_MPIPlusX sums the lengths): all make theirs when any must.
  if (const auto& comm = vectors_->communicator(); comm.size() > 1) resized = comm.max(resized ? 1.0 : 0.0) > 0.0;
  if (resized) y_ = vectors_->make(y);
  else std::copy(y.begin(), y.end(), vector_data(y_.get()));
  // A new particle set at the same time (inflow, outflow, migration) keeps the last step's size
  // (the diagnostics row of that step reports it); a state at another time has taken no step.
  if (t != t_) dt_ = 0.0;
  t_ = t;
  return resized;
}

std::span<const double> Integrator::state() const { return values(y_.get()); }

std::unique_ptr<Integrator> make_rk2(const IntegratorSettings& settings, OdeSystem& system,
                                     std::span<const double> y0, double t0, std::shared_ptr<StateVectors> vectors);

std::unique_ptr<Integrator> make_integrator(const IntegratorSettings& settings, OdeSystem& system,
                                            std::span<const double> y0, double t0,
                                            std::shared_ptr<StateVectors> vectors) {
  switch (settings.method) {
    case IntegratorMethod::rk2: return make_rk2(settings, system, y0, t0, std::move(vectors));
    case IntegratorMethod::arkode: return make_arkode(settings, system, y0, t0, ArkodeOptions{}, std::move(vectors));
    case IntegratorMethod::cvode: return make_cvode(settings, system, y0, t0, std::move(vectors));
  }
  throw std::invalid_argument("unknown integrator method");
}

std::string integrator_setting(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace sphark
