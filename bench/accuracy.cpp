// `sphark bench accuracy`: work–precision of the integrators on a shock tube (bench_accuracy.hpp).
#include "accuracy.hpp"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <ostream>
#include <sstream>

#include "sphark/analysis/shock_tube.hpp"
#include "sphark/config.hpp"
#include "sphark/setup.hpp"
#include "sphark/simulation.hpp"

namespace sphark::bench {

IntegratorSetting parse_setting(const std::string& spec) {
  IntegratorSetting s;
  s.label = spec;
  std::stringstream in(spec);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto first = item.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    item = item.substr(first);
    if (item.find('=') == std::string::npos)
      throw CaseError("integrator setting '" + spec + "': '" + item + "' is not KEY=VALUE (keys of [integrator])");
    s.overrides.push_back("integrator." + item);
  }
  if (s.overrides.empty()) throw CaseError("integrator setting '" + spec + "' is empty");
  return s;
}

std::vector<IntegratorSetting> default_accuracy_settings() {
  std::vector<IntegratorSetting> out;
  for (const char* K : {"0.3", "0.15", "0.075"}) out.push_back(parse_setting(std::string("method=rk2,courant=") + K));
  for (const char* K : {"0.3", "0.15"})
    out.push_back(parse_setting(std::string("method=arkode,mode=fixed,table=midpoint,courant=") + K));
  for (const char* K : {"0.3", "0.15", "0.075"})
    out.push_back(parse_setting(std::string("method=arkode,mode=fixed,table=HEUN_EULER_2_1_2,courant=") + K));
  struct Adaptive {
    const char* prefix;
    int tightest;  // exponent of the smallest rtol
  };
  const Adaptive adaptive[] = {{"method=arkode,mode=adaptive,table=HEUN_EULER_2_1_2", 6},
                               {"method=arkode,mode=adaptive,table=BOGACKI_SHAMPINE_4_2_3", 8},
                               {"method=arkode,mode=adaptive,table=ZONNEVELD_5_3_4", 8},
                               {"method=arkode,mode=adaptive,table=DORMAND_PRINCE_7_4_5", 8},
                               {"method=cvode", 8}};
  for (const auto& a : adaptive)
    for (int e = 3; e <= a.tightest; ++e) {
      std::ostringstream spec;
      spec << a.prefix << ",rtol=1e-" << e << ",atol=1e-" << e + 2 << ",courant=0.3";
      out.push_back(parse_setting(spec.str()));
    }
  return out;
}

CaseRun finish_case(const Simulation& sim, double wall_seconds, std::optional<std::string> failure) {
  CaseRun r;
  const SphSystem& sys = sim.system();
  r.failed = failure.has_value();
  r.error = failure.value_or("");
  r.wall_seconds = wall_seconds;
  r.time = sim.time();
  r.counters = sim.integrator().counters();
  r.state = gas_state(sys, sim.state());
  r.layout = StateLayout{sys.layout().dimension, sys.gas_count(), 0};
  for (std::size_t i = 0; i < sys.particle_count(); ++i)
    if (sys.is_gas(i)) r.mass.push_back(sys.particles().mass[i]);
  r.h = sys.h();
  r.spacing = sim.initial_conditions().spacing;
  if (!r.failed && !physical_state(r)) {
    r.failed = true;
    r.error = "non-physical final state (NaN, or density/energy <= 0) at t = " + std::to_string(r.time);
  }
  return r;
}

CaseRun run_case(const Scene& scene, int threads) {
  using Clock = std::chrono::steady_clock;
  Simulation sim(scene, threads);  // the whole scene: boundaries included
  const auto t0 = Clock::now();
  std::optional<std::string> failure;
  try {
    sim.advance_to(scene.end_time());
  } catch (const IntegrationError& e) {
    failure = describe_failure(e, 0);
  }
  return finish_case(sim, std::chrono::duration<double>(Clock::now() - t0).count(), failure);
}

bool physical_state(const CaseRun& r) {
  for (double v : r.state)
    if (!std::isfinite(v)) return false;
  const ConstStateView y(r.state.data(), r.layout);
  for (std::size_t i = 0; i < y.count(); ++i)
    if (!(y.rho(i) > 0.0) || !(y.e(i) >= 0.0)) return false;
  return true;
}

namespace {

struct Differences {
  double density, velocity, position;
};
// Mean over the particles whose reference x lies in the window of |q − q_ref| (same ids).
Differences difference(const CaseRun& a, const CaseRun& ref, double wmin, double wmax) {
  if (a.state.size() != ref.state.size()) return {NAN, NAN, NAN};
  const ConstStateView x(a.state.data(), ref.layout), r(ref.state.data(), ref.layout);
  double dr = 0.0, du = 0.0, dx = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < r.count(); ++i) {
    if (r.x(i, 0) < wmin || r.x(i, 0) > wmax) continue;
    ++count;
    dr += std::abs(x.rho(i) - r.rho(i));
    du += std::abs(x.u(i, 0) - r.u(i, 0));
    dx += std::abs(x.x(i, 0) - r.x(i, 0));
  }
  if (count == 0) return {NAN, NAN, NAN};
  return {dr / double(count), du / double(count), dx / double(count)};
}

std::string fmt(double v) {
  std::ostringstream o;
  o << std::setprecision(6) << v;
  return o.str();
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string json_number(double v) { return std::isfinite(v) ? fmt(v) : "null"; }

const char* method_name(IntegratorMethod m) {
  switch (m) {
    case IntegratorMethod::rk2: return "rk2";
    case IntegratorMethod::arkode: return "arkode";
    case IntegratorMethod::cvode: return "cvode";
  }
  return "?";
}

}  // namespace

std::vector<AccuracyResult> run_accuracy(const AccuracyOptions& o) {
  const auto settings = o.settings.empty() ? default_accuracy_settings() : o.settings;
  std::vector<AccuracyResult> out;
  const Scene probe = load_scene(o.case_file);
  const auto tube = analysis::shock_tube_of(probe);
  const std::size_t total = o.counts.size() * settings.size();
  std::size_t done = 0;
  const auto scene_of_count = [&](std::size_t n, const IntegratorSetting& s) {
    std::vector<std::string> ov = {"particles.count=" + std::to_string(n)};
    if (o.end_time) ov.push_back("output.times=[" + fmt(*o.end_time) + "]");
    ov.insert(ov.end(), s.overrides.begin(), s.overrides.end());
    return load_scene(o.case_file, ov);
  };
  // Every count and setting through the case reader before the first run: a bad one stops the
  // bench before it has spent minutes on the others.
  for (std::size_t n : o.counts) {
    scene_of_count(n, o.reference);
    for (const auto& s : settings) scene_of_count(n, s);
  }
  for (std::size_t n : o.counts) {
    const auto scene_of = [&](const IntegratorSetting& s) { return scene_of_count(n, s); };
    if (o.progress) *o.progress << "bench accuracy: N = " << n << ": reference " << o.reference.label << " ..." << std::flush;
    const CaseRun ref = run_case(scene_of(o.reference), o.threads);
    if (ref.failed) throw std::runtime_error("the reference run failed: " + ref.error);
    double ref_error = std::numeric_limits<double>::quiet_NaN();
    if (o.check_reference) {
      const CaseRun check = run_case(scene_of(o.reference_check), o.threads);
      if (!check.failed) ref_error = difference(ref, check, o.window_min, o.window_max).density;
    }
    if (o.progress) {
      *o.progress << " " << std::setprecision(3) << ref.wall_seconds << " s, " << ref.counters.steps << " steps; ";
      if (o.check_reference) *o.progress << "its own time-stepping error ~" << ref_error << "\n";
      else *o.progress << "its own time-stepping error not estimated (--no-reference-check)\n";
    }
    for (const auto& s : settings) {
      const Scene scene = scene_of(s);
      AccuracyResult r;
      r.case_name = scene.name;
      r.label = s.label;
      r.n = n;
      r.integrator = scene.integrator;
      const CaseRun run = run_case(scene, o.threads);
      r.failed = run.failed;
      r.error = run.error;
      r.end_time = run.time;
      r.wall_seconds = run.wall_seconds;
      r.counters = run.counters;
      r.n = run.layout.n;
      r.reference_error = ref_error;
      if (!run.failed) {
        r.l1 = analysis::l1_errors_of_state(tube, run.layout, run.state, run.time, o.window_min, o.window_max);
        const auto d = difference(run, ref, o.window_min, o.window_max);
        r.dt_error_density = d.density;
        r.dt_error_velocity = d.velocity;
        r.dt_error_position = d.position;
      } else {
        r.l1 = {NAN, NAN, NAN, 0};
        r.dt_error_density = r.dt_error_velocity = r.dt_error_position = NAN;
      }
      ++done;
      if (o.progress) {
        *o.progress << "[" << done << "/" << total << "] N = " << n << " " << s.label << ": ";
        if (r.failed) *o.progress << "FAILED: " << r.error << "\n";
        else
          *o.progress << std::setprecision(3) << r.wall_seconds << " s, " << r.counters.steps << " steps ("
                      << r.counters.rejected << " rejected), " << r.counters.rhs_evaluations << " Rhs, L1(rho) "
                      << r.l1.density << ", dt error " << r.dt_error_density << "\n";
      }
      out.push_back(std::move(r));
    }
  }
  return out;
}

std::string accuracy_csv(const std::vector<AccuracyResult>& rs) {
  std::ostringstream o;
  o << "case,n,setting,method,mode,table,courant,rtol,atol,failed,wall_s,steps,rejected,rhs_calls,rhs_evaluations,"
       "stability_limited,accuracy_limited,l1_density,l1_pressure,l1_velocity,dt_error_density,dt_error_velocity,"
       "dt_error_position,reference_error,error\n";
  for (const auto& r : rs) {
    const bool adaptive = r.integrator.method == IntegratorMethod::cvode ||
                          (r.integrator.method == IntegratorMethod::arkode && r.integrator.mode == StepMode::adaptive);
    o << r.case_name << "," << r.n << ",\"" << r.label << "\"," << method_name(r.integrator.method) << ","
      << (adaptive ? "adaptive" : "fixed") << ","
      << (r.integrator.method == IntegratorMethod::arkode ? r.integrator.table : "") << "," << fmt(r.integrator.courant_number)
      << "," << (adaptive ? fmt(r.integrator.rtol) : "") << "," << (adaptive ? fmt(r.integrator.atol) : "") << ","
      << (r.failed ? 1 : 0) << "," << fmt(r.wall_seconds) << "," << r.counters.steps << "," << r.counters.rejected
      << "," << r.counters.rhs_calls << "," << r.counters.rhs_evaluations << "," << r.counters.stability_limited << ","
      << r.counters.accuracy_limited << "," << fmt(r.l1.density) << "," << fmt(r.l1.pressure) << ","
      << fmt(r.l1.velocity) << "," << fmt(r.dt_error_density) << "," << fmt(r.dt_error_velocity) << ","
      << fmt(r.dt_error_position) << "," << fmt(r.reference_error) << ",\"" << r.error << "\"\n";
  }
  return o.str();
}

std::string accuracy_json(const std::vector<AccuracyResult>& rs) {
  std::ostringstream o;
  o << "[\n";
  for (std::size_t k = 0; k < rs.size(); ++k) {
    const auto& r = rs[k];
    const bool adaptive = r.integrator.method == IntegratorMethod::cvode ||
                          (r.integrator.method == IntegratorMethod::arkode && r.integrator.mode == StepMode::adaptive);
    o << "  {\"case\": " << json_string(r.case_name) << ", \"n\": " << r.n << ", \"setting\": " << json_string(r.label)
      << ", \"method\": " << json_string(method_name(r.integrator.method))
      << ", \"mode\": " << json_string(adaptive ? "adaptive" : "fixed")
      << ", \"table\": " << json_string(r.integrator.method == IntegratorMethod::arkode ? r.integrator.table : "")
      << ", \"courant\": " << json_number(r.integrator.courant_number)
      << ", \"rtol\": " << (adaptive ? json_number(r.integrator.rtol) : "null")
      << ", \"atol\": " << (adaptive ? json_number(r.integrator.atol) : "null")
      << ", \"failed\": " << (r.failed ? "true" : "false") << ", \"error\": " << json_string(r.error)
      << ", \"wall_s\": " << json_number(r.wall_seconds) << ", \"steps\": " << r.counters.steps
      << ", \"rejected\": " << r.counters.rejected << ", \"rhs_calls\": " << r.counters.rhs_calls
      << ", \"rhs_evaluations\": " << r.counters.rhs_evaluations
      << ", \"stability_limited\": " << r.counters.stability_limited
      << ", \"accuracy_limited\": " << r.counters.accuracy_limited << ", \"l1_density\": " << json_number(r.l1.density)
      << ", \"l1_pressure\": " << json_number(r.l1.pressure) << ", \"l1_velocity\": " << json_number(r.l1.velocity)
      << ", \"dt_error_density\": " << json_number(r.dt_error_density)
      << ", \"dt_error_velocity\": " << json_number(r.dt_error_velocity)
      << ", \"dt_error_position\": " << json_number(r.dt_error_position)
      << ", \"reference_error\": " << json_number(r.reference_error) << "}" << (k + 1 < rs.size() ? "," : "") << "\n";
  }
  o << "]\n";
  return o.str();
}

}  // namespace sphark::bench
