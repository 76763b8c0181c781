#include "sphark/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "sphark/config.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/boundary/boundaries.hpp"
#include "sphark/setup.hpp"

namespace sphark {
namespace {

using Clock = std::chrono::steady_clock;

// Gas particles beyond the line of a monaghan or morris side (SPEC §2.1–2.2: there should be none).
std::size_t beyond_walls(const Scene& scene, const System& sys, std::span<const double> y) {
  const auto& l = sys.layout();
  const int D = l.dimension;
  std::size_t count = 0;
  const std::vector<ParticleKind>* kinds = sys.kinds();
  for (std::size_t i = 0; i < l.n; ++i) {
    if (kinds && (*kinds)[i] != ParticleKind::gas) continue;
    bool out = false;
    for (int a = 0; a < D; ++a) {
      const double x = y[l.position() + i * D + a];
      for (int side = 0; side < 2; ++side) {
        const BoundaryKind k = scene.boundary[a][side];
        if (k != BoundaryKind::monaghan && k != BoundaryKind::morris) continue;
        out = out || (side == 0 ? x < scene.domain_min[a] : x > scene.domain_max[a]);
      }
    }
    count += out;
  }
  return count;
}

bool has_walls(const Scene& scene) {
  for (int a = 0; a < scene.dimension; ++a)
    for (int side = 0; side < 2; ++side)
      if (scene.boundary[a][side] == BoundaryKind::monaghan || scene.boundary[a][side] == BoundaryKind::morris)
        return true;
  return false;
}

Totals totals(const System& sys, std::span<const double> y) {
  const auto& l = sys.layout();
  const auto& m = sys.particles().mass;
  const int D = l.dimension;
  Totals t;
  const std::vector<ParticleKind>* kinds = sys.kinds();  // once: is_gas() asks per particle
  for (std::size_t i = 0; i < l.n; ++i) {
    if (kinds && (*kinds)[i] != ParticleKind::gas) continue;  // wall, inflow and buffer particles are not gas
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

}  // namespace

// Writes the state y at time t as one snapshot; periodic coordinates are wrapped into the domain.
void write_state_snapshot(io::SnapshotWriter& out, const System& sys, std::span<const double> y, double t, long step) {
  const auto& l = sys.layout();
  const auto& p = sys.parameters();
  const int D = l.dimension;
  // Gas particles only (boundary particles are machinery, not part of the solution).
  std::vector<std::size_t> gas;
  gas.reserve(l.n);
  for (std::size_t i = 0; i < l.n; ++i)
    if (sys.is_gas(i)) gas.push_back(i);
  const std::size_t n = gas.size();
  std::vector<double> pos(D * n), vel(D * n), rho(n), ene(n), pressure(n), mass(n);
  std::vector<std::int64_t> id(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = gas[k];
    for (int d = 0; d < D; ++d) {
      double x = y[l.position() + i * D + d];
      if (p.periodic[d]) {
        const double L = p.domain_max[d] - p.domain_min[d];
        x -= L * std::floor((x - p.domain_min[d]) / L);
      }
      pos[k * D + d] = x;
      vel[k * D + d] = y[l.velocity() + i * D + d];
    }
    rho[k] = y[l.density() + i];
    ene[k] = y[l.energy() + i];
    pressure[k] = sys.pressure(rho[k], ene[k]);
    mass[k] = sys.particles().mass[i];
    id[k] = sys.particles().id[i];
  }
  io::SnapshotData s;
  s.dimension = D;
  s.time = t;
  s.step = step;
  s.n = n;
  s.position = pos;
  s.velocity = vel;
  s.density = rho;
  s.internal_energy = ene;
  s.pressure = pressure;
  s.mass = mass;
  s.id = id;
  out.write_snapshot(s);
}

namespace {

void write_snapshot(io::SnapshotWriter& out, const System& sys, std::span<const double> y, double t, long step) {
  write_state_snapshot(out, sys, y, t, step);
}

// Where a restarted run starts (RunOptions::restart).
struct RestartPoint {
  std::vector<double> state;
  double time = 0.0;
  long step = 0, rhs_evaluations = 0;
  std::size_t index = 0;  // of the snapshot in the file
};

// Physics of two set-ups that must agree for a restart to be a continuation; "" if they do.
std::string physics_difference(const Scene& a, const InitialConditions& x, const Scene& b, const InitialConditions& y) {
  const auto& p = x.parameters;
  const auto& q = y.parameters;
  std::string d;
  const auto check = [&](bool same, const char* what) {
    if (!same) d += std::string(d.empty() ? "" : ", ") + what;
  };
  check(a.dimension == b.dimension, "dimension");
  check(p.gamma == q.gamma, "gamma");
  check(p.h == q.h, "smoothing length (particles.h_factor, count, regions)");
  check(p.viscosity.enabled == q.viscosity.enabled && p.viscosity.alpha == q.viscosity.alpha &&
            p.viscosity.beta == q.viscosity.beta && p.viscosity.epsilon == q.viscosity.epsilon,
        "viscosity");
  check(p.periodic == q.periodic && a.boundary == b.boundary, "boundary");
  check(p.domain_min == q.domain_min && p.domain_max == q.domain_max, "domain");
  check(p.external.uniform_enabled == q.external.uniform_enabled && p.external.uniform == q.external.uniform &&
            p.external.halo_enabled == q.external.halo_enabled,
        "external force");
  check(x.constants.id == y.constants.id && x.constants.mass == y.constants.mass, "particles (ids, masses)");
  return d;
}

// Reads the restart snapshot and checks it against the set-up of `scene` (CaseError if not usable).
RestartPoint load_restart(const Scene& scene, const InitialConditions& ic, const std::string& file, long k) {
  const std::string head = "--restart " + file + ": ";
  // Snapshots hold the gas only; boundary particles (walls, inflow zone, outflow buffer) and
  // the re-entry ids are not in them, so such a scene cannot be continued from one yet.
  for (auto kind : {BoundaryKind::monaghan, BoundaryKind::morris, BoundaryKind::inflow, BoundaryKind::outflow,
                    BoundaryKind::reentry})
    if (scene.has(kind))
      throw CaseError(head + "restart of a scene with walls, inflow, outflow or re-entry boundaries is not "
                             "supported yet (a snapshot holds the gas particles only)");
  io::OutputFile out;
  try {
    out = io::read_output(file);
  } catch (const std::exception& e) {
    throw CaseError(head + e.what());
  }
  if (out.snapshots.empty()) throw CaseError(head + "the file has no snapshot");
  const long count = static_cast<long>(out.snapshots.size());
  const long index = k < 0 ? count + k : k;
  if (index < 0 || index >= count)
    throw CaseError(head + "--restart-snapshot " + std::to_string(k) + ": the file has " + std::to_string(count) +
                    " snapshots (0 .. " + std::to_string(count - 1) + ", or -1 .. -" + std::to_string(count) + ")");
  const Scene stored = parse_scene(out.case_text, file + ":/case");
  const InitialConditions stored_ic = make_initial_conditions(stored);
  if (const std::string d = physics_difference(scene, ic, stored, stored_ic); !d.empty())
    throw CaseError(head + "the case differs from the one stored in the file in: " + d +
                    " (a restart must continue the same physics)");
  const io::Snapshot& s = out.snapshots[static_cast<std::size_t>(index)];
  const std::size_t n = ic.constants.id.size();
  if (s.size() != n || s.id != ic.constants.id || s.mass != ic.constants.mass)
    throw CaseError(head + "snapshot " + std::to_string(index) + " holds " + std::to_string(s.size()) +
                    " particles whose ids or masses are not those of the case's " + std::to_string(n));
  const StateLayout l{scene.dimension, n, 0};
  if (ic.state.size() != l.size())
    throw CaseError(head + "the scene has wall particles, whose density and energy a snapshot does not hold");
  RestartPoint r;
  r.state.resize(l.size());
  std::copy(s.position.begin(), s.position.end(), r.state.begin() + l.position());
  std::copy(s.velocity.begin(), s.velocity.end(), r.state.begin() + l.velocity());
  std::copy(s.density.begin(), s.density.end(), r.state.begin() + l.density());
  std::copy(s.internal_energy.begin(), s.internal_energy.end(), r.state.begin() + l.energy());
  r.time = s.time;
  r.step = static_cast<long>(s.step);
  r.index = static_cast<std::size_t>(index);
  // Rhs evaluations so far: from the diagnostics row of that step (0 for the initial one).
  for (std::size_t i = 0; i < out.diagnostics.size(); ++i)
    if (out.diagnostics.step[i] == s.step) r.rhs_evaluations = static_cast<long>(out.diagnostics.rhs_evals[i]);
  return r;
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
    system = make_scene_system(scene, ic);
  } catch (const std::invalid_argument& e) {
    throw CaseError(scene.name + ": " + e.what());
  }
  system->set_threads(opt.threads);

  RunSummary summary;
  RestartPoint start;
  if (!opt.restart.empty()) start = load_restart(scene, ic, opt.restart, opt.restart_snapshot);
  const std::vector<double>& y0 = opt.restart.empty() ? ic.state : start.state;
  const long step0 = start.step, evals0 = start.rhs_evaluations;
  summary.start_time = start.time;
  summary.start_step = step0;
  summary.output = !opt.output.empty() ? opt.output : !scene.output.file.empty() ? scene.output.file : scene.name + ".h5";
  for (std::size_t i = 0; i < system->particle_count(); ++i) summary.particles += system->is_gas(i);
  summary.spacing = ic.spacing;
  summary.h = system->h();
  if (!opt.restart.empty()) {
    std::error_code ec;
    if (std::filesystem::equivalent(summary.output, opt.restart, ec))
      throw CaseError("--restart " + opt.restart + ": the output must be another file (-o FILE)");
  }

  // The output is opened before any work, so a path that cannot be written fails first.
  io::SnapshotWriter out(summary.output, scene.dimension, scene.gamma, scene.case_text, opt.overwrite);
  auto integrator = make_integrator(scene.integrator, *system, y0, start.time);

  std::ostream* log = opt.verbosity == Verbosity::quiet ? nullptr : opt.log;
  if (log)
    *log << "sphark: " << scene.name << ": " << summary.particles << " particles"
         << (system->particle_count() > summary.particles
                 ? " (+" + std::to_string(system->particle_count() - summary.particles) + " boundary)"
                 : std::string())
         << ", D = " << scene.dimension
         << ", spacing " << ic.spacing << ", h " << system->h() << ", " << integrator->description() << ", to t = "
         << scene.end_time() << " -> " << summary.output << "\n";
  if (log && !opt.restart.empty())
    *log << "sphark: restart from " << opt.restart << " snapshot " << start.index << ": t = " << start.time
         << ", step " << step0 << "\n";

  summary.initial = totals(*system, integrator->state());
  summary.has_walls = has_walls(scene);
  if (scene.output.initial_snapshot) write_snapshot(out, *system, integrator->state(), start.time, step0);

  auto last_progress = Clock::now();
  const double t_end = scene.end_time();
  try {
    for (double t_out : scene.output.times) {
      if (t_out <= start.time) continue;  // before the restart point
      while (integrator->time() < t_out) {
        if (step0 + integrator->counters().steps >= scene.integrator.max_steps)
          throw IntegrationError("integrator.max_steps = " + std::to_string(scene.integrator.max_steps) + " reached",
                                 integrator->time(), integrator->counters().steps, std::nullopt);
        integrator->step(t_out);
        // Between steps: inflow, outflow, re-entry (a new particle set re-initialises the integrator).
        if (system->has_particle_actions())
          if (auto y = system->update_particle_set(integrator->time(), integrator->state()))
            integrator->reinitialize(*y, integrator->time());
        const auto c = integrator->counters();
        if (summary.has_walls) {
          const std::size_t beyond = beyond_walls(scene, *system, integrator->state());
          summary.beyond_walls_max = std::max(summary.beyond_walls_max, beyond);
          summary.beyond_walls_particle_steps += static_cast<long>(beyond);
        }
        const Totals tot = totals(*system, integrator->state());
        out.append_diagnostics({integrator->time(), integrator->last_step(), step0 + c.steps,
                                evals0 + c.rhs_evaluations, tot.mass, tot.momentum, tot.energy});
        if (log && opt.verbosity == Verbosity::verbose)
          *log << "step " << step0 + c.steps << " t = " << integrator->time() << " dt = " << integrator->last_step() << "\n";
        if (log && opt.progress && Clock::now() - last_progress > std::chrono::milliseconds(500)) {
          last_progress = Clock::now();
          const double elapsed = std::chrono::duration<double>(last_progress - wall0).count();
          const double frac = (integrator->time() - start.time) / (t_end - start.time);
          *log << "\r  t = " << std::setprecision(4) << integrator->time() << " / " << t_end << "  step " << step0 + c.steps
               << "  dt = " << std::setprecision(3) << integrator->last_step() << "  n = " << summary.particles
               << "  left ~" << format_duration(frac > 0 ? elapsed * (1 - frac) / frac : 0.0) << "    " << std::flush;
        }
      }
      write_snapshot(out, *system, integrator->state(), integrator->time(), step0 + integrator->counters().steps);
    }
  } catch (const IntegrationError& e) {
    std::ostringstream msg;
    msg << "integration stopped at t = " << std::setprecision(10) << e.time << ", step " << step0 + e.step << ": "
        << e.what();
    if (e.rhs_failure)
      msg << " (particle id " << e.rhs_failure->particle_id << ": " << e.rhs_failure->reason << " at t = "
          << e.rhs_failure->time << ")";
    summary.failed = true;
    summary.error = msg.str();
    // Keep the state the failing step started from (the last accepted one), as a last snapshot.
    write_snapshot(out, *system, integrator->state(), integrator->time(), step0 + integrator->counters().steps);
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
         << ", energy drift " << (summary.final.energy - summary.initial.energy) / summary.initial.energy;
    if (summary.has_walls)
      *log << "; gas beyond a wall line: " << summary.beyond_walls_max << " at most at one step, "
           << summary.beyond_walls_particle_steps << " particle-steps";
    *log << "\n";
    if (opt.verbosity == Verbosity::verbose) {
      const auto& p = system->profile();
      *log << "sphark: time: Rhs " << p.total_seconds << " s (neighbour build and gather " << p.build_seconds
           << " s, pair loop " << p.pair_seconds << " s), the rest " << summary.wall_seconds - p.total_seconds
           << " s (integrator, output, set-up)\n";
    }
  }
  return summary;
}

}  // namespace sphark
