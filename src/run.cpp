#include "sphark/run.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "sphark/io/hdf5_output.hpp"
#include "sphark/setup.hpp"

namespace sphark {
namespace {

using Clock = std::chrono::steady_clock;

Totals totals(const System& sys, std::span<const double> y) {
  const auto& l = sys.layout();
  const auto& m = sys.particles().mass;
  const int D = l.dimension;
  Totals t;
  for (std::size_t i = 0; i < l.n; ++i) {
    double u2 = 0.0;
    for (int d = 0; d < D; ++d) {
      const double u = y[l.velocity() + i * D + d];
      t.momentum[d] += m[i] * u;
      u2 += u * u;
    }
    t.mass += m[i];
    t.energy += m[i] * (0.5 * u2 + y[l.energy() + i]);
  }
  return t;
}

// Writes the state y at time t as one snapshot; periodic coordinates are wrapped into the domain.
void write_snapshot(io::SnapshotWriter& out, const System& sys, std::span<const double> y, double t, long step) {
  const auto& l = sys.layout();
  const auto& p = sys.parameters();
  const int D = l.dimension;
  std::vector<double> pos(y.begin() + l.position(), y.begin() + l.position() + D * l.n);
  for (std::size_t i = 0; i < l.n; ++i)
    for (int d = 0; d < D; ++d)
      if (p.periodic[d]) {
        const double L = p.domain_max[d] - p.domain_min[d];
        double& x = pos[i * D + d];
        x -= L * std::floor((x - p.domain_min[d]) / L);
      }
  std::vector<double> pressure(l.n);
  for (std::size_t i = 0; i < l.n; ++i) pressure[i] = sys.pressure(y[l.density() + i], y[l.energy() + i]);
  io::SnapshotData s;
  s.dimension = D;
  s.time = t;
  s.step = step;
  s.n = l.n;
  s.position = pos;
  s.velocity = y.subspan(l.velocity(), D * l.n);
  s.density = y.subspan(l.density(), l.n);
  s.internal_energy = y.subspan(l.energy(), l.n);
  s.pressure = pressure;
  s.mass = sys.particles().mass;
  s.id = sys.particles().id;
  out.write_snapshot(s);
}

std::string format_duration(double s) {
  std::ostringstream o;
  if (s < 60) o << std::fixed << std::setprecision(1) << s << " s";
  else if (s < 3600) o << int(s / 60) << " min " << int(std::fmod(s, 60)) << " s";
  else o << int(s / 3600) << " h " << int(std::fmod(s, 3600) / 60) << " min";
  return o.str();
}

}  // namespace

RunSummary run(const Scene& scene, const RunOptions& opt) {
  const auto wall0 = Clock::now();
  InitialConditions ic = make_initial_conditions(scene);
  std::unique_ptr<System> system;
  try {
    system = make_system(ic.parameters, ic.constants);
  } catch (const std::invalid_argument& e) {
    throw CaseError(scene.name + ": " + e.what());
  }
  system->set_threads(opt.threads);

  RunSummary summary;
  summary.output = !opt.output.empty() ? opt.output : !scene.output.file.empty() ? scene.output.file : scene.name + ".h5";
  summary.particles = system->particle_count();
  summary.spacing = ic.spacing;
  summary.h = system->h();

  // The output is opened before any work, so a path that cannot be written fails first.
  io::SnapshotWriter out(summary.output, scene.dimension, scene.gamma, scene.case_text, opt.overwrite);
  auto integrator = make_integrator(scene.integrator, *system, ic.state, 0.0);

  std::ostream* log = opt.verbosity == Verbosity::quiet ? nullptr : opt.log;
  if (log)
    *log << "sphark: " << scene.name << ": " << summary.particles << " particles, D = " << scene.dimension
         << ", spacing " << ic.spacing << ", h " << system->h() << ", " << integrator->description() << ", to t = "
         << scene.end_time() << " -> " << summary.output << "\n";

  summary.initial = totals(*system, integrator->state());
  if (scene.output.initial_snapshot) write_snapshot(out, *system, integrator->state(), 0.0, 0);

  auto last_progress = Clock::now();
  const double t_end = scene.end_time();
  try {
    for (double t_out : scene.output.times) {
      while (integrator->time() < t_out) {
        if (integrator->counters().steps >= scene.integrator.max_steps)
          throw IntegrationError("integrator.max_steps = " + std::to_string(scene.integrator.max_steps) + " reached",
                                 integrator->time(), integrator->counters().steps, std::nullopt);
        integrator->step(t_out);
        const auto c = integrator->counters();
        const Totals tot = totals(*system, integrator->state());
        out.append_diagnostics({integrator->time(), integrator->last_step(), c.steps, c.rhs_evaluations, tot.mass,
                                tot.momentum, tot.energy});
        if (log && opt.verbosity == Verbosity::verbose)
          *log << "step " << c.steps << " t = " << integrator->time() << " dt = " << integrator->last_step() << "\n";
        if (log && opt.progress && Clock::now() - last_progress > std::chrono::milliseconds(500)) {
          last_progress = Clock::now();
          const double elapsed = std::chrono::duration<double>(last_progress - wall0).count();
          const double frac = integrator->time() / t_end;
          *log << "\r  t = " << std::setprecision(4) << integrator->time() << " / " << t_end << "  step " << c.steps
               << "  dt = " << std::setprecision(3) << integrator->last_step() << "  n = " << summary.particles
               << "  left ~" << format_duration(frac > 0 ? elapsed * (1 - frac) / frac : 0.0) << "    " << std::flush;
        }
      }
      write_snapshot(out, *system, integrator->state(), integrator->time(), integrator->counters().steps);
    }
  } catch (const IntegrationError& e) {
    std::ostringstream msg;
    msg << "integration stopped at t = " << std::setprecision(10) << e.time << ", step " << e.step << ": " << e.what();
    if (e.rhs_failure)
      msg << " (particle id " << e.rhs_failure->particle_id << ": " << e.rhs_failure->reason << " at t = "
          << e.rhs_failure->time << ")";
    summary.failed = true;
    summary.error = msg.str();
    // Keep the state the failing step started from, as a last snapshot.
    write_snapshot(out, *system, integrator->state(), integrator->time(), integrator->counters().steps);
  }
  if (log && opt.progress) *log << "\r" << std::string(100, ' ') << "\r";
  out.close();

  summary.end_time = integrator->time();
  summary.counters = integrator->counters();
  summary.final = totals(*system, integrator->state());
  summary.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  if (log) {
    double p0 = 0.0, dp = 0.0;
    for (int d = 0; d < 3; ++d) {
      p0 += std::abs(summary.initial.momentum[d]);
      dp = std::max(dp, std::abs(summary.final.momentum[d] - summary.initial.momentum[d]));
    }
    *log << "sphark: " << (summary.failed ? "FAILED: " + summary.error + "\n        " : "done: ") << summary.counters.steps
         << " steps, " << summary.counters.rhs_evaluations << " Rhs evaluations, " << std::setprecision(3)
         << summary.wall_seconds << " s wall; mass error "
         << std::abs(summary.final.mass - summary.initial.mass) / summary.initial.mass << ", momentum change " << dp
         << ", energy drift " << (summary.final.energy - summary.initial.energy) / summary.initial.energy << "\n";
  }
  return summary;
}

}  // namespace sphark
