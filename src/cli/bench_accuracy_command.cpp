// sphark bench accuracy [CASE] [--counts N...] [--settings SPEC...] [--csv F] [--json F]
// Work–precision of the integrators (bench_accuracy.hpp); progress on stderr, CSV on stdout.
#include <iostream>

#include "commands.hpp"
#include "options.hpp"
#include "bench/accuracy.hpp"
#include "sphark/run.hpp"

namespace sphark::cli {

Command add_bench_accuracy(CLI::App& bench) {
  struct Options {
    std::string case_file;  // empty: default_case("shock_tube_1d.toml")
    std::vector<std::size_t> counts;
    std::vector<std::string> settings;
    std::string reference;
    OutputFiles files;
    double end_time = 0.0;
    bool no_reference_check = false, strip = false;
    int threads = 1;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = bench.add_subcommand(
      "accuracy",
      "Work-precision run: integrator settings x particle counts on a shock tube; wall time, steps, Rhs evaluations, "
      "L1 errors against the exact Riemann solution and the time-stepping error against a small-step reference.");
  auto* case_file =
      cmd->add_option("case", o->case_file, "Shock-tube case file (default cases/shock_tube_1d.toml: ./cases, else the installed ones)")->check(CLI::ExistingFile);
  cmd->add_option("--counts", o->counts, "Particle counts (default 200 1000 5000; with --strip the case's count)")
      ->check(whole_number(1, max_particle_count));
  cmd->add_option("--settings", o->settings,
                  "Integrator settings, each a comma-separated list of [integrator] keys, e.g. "
                  "'method=arkode,mode=adaptive,table=DORMAND_PRINCE_7_4_5,rtol=1e-6' (default: the built-in grid)");
  cmd->add_option("--reference", o->reference,
                  "Reference setting (default 'method=arkode,mode=fixed,table=DORMAND_PRINCE_7_4_5,courant=0.01875')");
  cmd->add_flag("--no-reference-check", o->no_reference_check,
                "Do not estimate the reference's own error (a second reference at half its Courant number)");
  cmd->add_flag("--strip", o->strip, "The 2D strip (cases/shock_tube_2d.toml) instead of CASE")->excludes(case_file);
  cmd->add_option("--end-time", o->end_time, "End time (default: the case's last output time)")
      ->check(real_number(0, 1e6, true));
  cmd->add_option("--threads", o->threads, "Threads of the Rhs (default 1: stable timings; 0: OpenMP's)")
      ->check(whole_number(0, max_threads));
  add_output_files(*cmd, o->files);
  return [cmd, o]() -> int {
    if (!*cmd) return -1;
    if (const int status = o->files.check()) return status;
    try {
      ::sphark::bench::AccuracyOptions a;
      a.case_file = o->strip ? default_case("shock_tube_2d.toml")
                    : o->case_file.empty() ? default_case("shock_tube_1d.toml")
                                           : o->case_file;
      if (o->strip || o->case_file.empty()) std::cerr << "sphark bench accuracy: the case " << a.case_file << "\n";
      if (!o->counts.empty()) a.counts = o->counts;
      else if (o->strip) a.counts = {30000};
      for (const auto& s : o->settings) a.settings.push_back(::sphark::bench::parse_setting(s));
      if (!o->reference.empty()) {
        a.reference = ::sphark::bench::parse_setting(o->reference);
        a.check_reference = false;
      }
      if (o->no_reference_check) a.check_reference = false;
      if (o->end_time > 0) a.end_time = o->end_time;
      a.threads = o->threads;
      a.progress = &std::cerr;
      const auto results = ::sphark::bench::run_accuracy(a);
      std::cout << ::sphark::bench::accuracy_csv(results);
      return o->files.write(::sphark::bench::accuracy_csv(results), ::sphark::bench::accuracy_json(results))
                 ? 0
                 : ::sphark::exit_io_error;
    } catch (const std::exception& e) {
      std::cerr << "sphark bench accuracy: " << e.what() << "\n";
      return ::sphark::exit_bad_input;
    }
  };
}

}  // namespace sphark::cli
