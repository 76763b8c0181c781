#include "sphark/integrate/integrator.hpp"

#include <nvector/nvector_serial.h>

#include <algorithm>

namespace sphark {

SundialsContext::SundialsContext() {
  if (SUNContext_Create(nullptr, &ctx_) != 0) throw std::runtime_error("SUNContext_Create failed");
}
SundialsContext::~SundialsContext() { SUNContext_Free(&ctx_); }

Integrator::Integrator(OdeSystem& system, std::span<const double> y0, double t0) : system_(system), t_(t0) {
  if (y0.size() != system.state_size())
    throw std::invalid_argument("initial state has " + std::to_string(y0.size()) + " values, the system " +
                                std::to_string(system.state_size()));
  y_ = N_VNew_Serial(static_cast<sunindextype>(y0.size()), ctx_);
  if (!y_) throw std::runtime_error("N_VNew_Serial failed");
  std::copy(y0.begin(), y0.end(), N_VGetArrayPointer(y_));
}

Integrator::~Integrator() { N_VDestroy(y_); }

bool Integrator::replace_state(std::span<const double> y, double t) {
  if (y.size() != system_.state_size())
    throw std::invalid_argument("reinitialize: the state has " + std::to_string(y.size()) + " values, the system " +
                                std::to_string(system_.state_size()));
  const bool resized = static_cast<std::size_t>(N_VGetLength(y_)) != y.size();
  if (resized) {
    N_Vector v = N_VNew_Serial(static_cast<sunindextype>(y.size()), ctx_);
    if (!v) throw std::runtime_error("N_VNew_Serial failed");
    N_VDestroy(y_);
    y_ = v;
  }
  std::copy(y.begin(), y.end(), N_VGetArrayPointer(y_));
  t_ = t;
  dt_ = 0.0;
  return resized;
}

std::span<const double> Integrator::state() const {
  return {N_VGetArrayPointer(y_), static_cast<std::size_t>(N_VGetLength(y_))};
}

std::unique_ptr<Integrator> make_rk2(const IntegratorSettings& settings, OdeSystem& system,
                                     std::span<const double> y0, double t0);

std::unique_ptr<Integrator> make_integrator(const IntegratorSettings& settings, OdeSystem& system,
                                            std::span<const double> y0, double t0) {
  switch (settings.method) {
    case IntegratorMethod::rk2: return make_rk2(settings, system, y0, t0);
    case IntegratorMethod::arkode: return make_arkode(settings, system, y0, t0, ArkodeOptions{});
    case IntegratorMethod::cvode: return make_cvode(settings, system, y0, t0);
  }
  throw std::invalid_argument("unknown integrator method");
}

}  // namespace sphark
