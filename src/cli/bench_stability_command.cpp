// sphark bench stability [--parts P...] [--count N] [--courants K...] [--methods M...] [--csv F] [--json F]
// Stability stress tests of the integrators (bench_accuracy.hpp, src/bench_stability.cpp).
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "options.hpp"
#include "bench/accuracy.hpp"
#include "sphark/run.hpp"

namespace sphark::cli {

Command add_bench_stability(CLI::App& bench) {
  auto o = std::make_shared<::sphark::bench::StabilityOptions>();
  auto files = std::make_shared<OutputFiles>();
  auto* cmd = bench.add_subcommand(
      "stability",
      "Stability stress tests: (a) Courant sweep of every fixed-step method on the paper's shock tube, (b) strong "
      "shocks (p ratio 1e2, 1e4, 1e6), (c) 2D Sedov-Taylor blast radius, (d) 2D Noh post-shock density, (e) a long "
      "periodic sound-wave run with its energy drift.");
  cmd->add_option("--parts", o->parts, "Parts to run (default all)")->check(one_of(o->parts));
  auto* cases = cmd->add_option("--cases", o->cases_dir,
                                "Directory of the case files (default: ./cases, else the installed ones)")
                    ->check(non_empty("directory"));
  cmd->add_option("--count", o->count, "Shock-tube particles for courant and strong (default 1000)")
      ->check(whole_number(1, max_particle_count));
  // The sweep's default goes to 2, past every method's limit; 10 is far beyond any of them.
  cmd->add_option("--courants", o->courants, "Courant numbers of the sweep (default 0.05 0.1 0.2 ... 1 1.2 ... 2)")
      ->check(real_number(0, 10, true));
  std::vector<std::string> methods{"rk2"};
  methods.insert(methods.end(), ::sphark::erk_table_names().begin(), ::sphark::erk_table_names().end());
  cmd->add_option("--methods", o->methods, "Fixed-step methods of the sweep: rk2 and ERK table names (default all)")
      ->check(one_of(methods));
  cmd->add_option("--long-steps", o->long_steps, "Steps of the long run (default 100000)")->check(whole_number(1, 1e9));
  cmd->add_option("--threads", o->threads, "Threads of the Rhs (default 0: OpenMP's)")->check(whole_number(0, max_threads));
  cmd->add_option("--survey", o->survey,
                  "Settings of parts strong/sedov/noh/long, as in bench accuracy --settings, e.g. 'method=rk2,courant=0.3'");
  cmd->add_option("--sedov-set", o->sedov_overrides, "Overrides of cases/sedov_2d.toml, e.g. particles.count=40000");
  cmd->add_option("--noh-set", o->noh_overrides, "Overrides of cases/noh_2d.toml, e.g. particles.count=10000");
  add_output_files(*cmd, *files);
  return [cmd, o, files, cases]() -> int {
    if (!*cmd) return -1;
    if (cases->count() == 0) {  // the directory of the default cases (default_case)
      try {
        o->cases_dir = std::filesystem::path(default_case("shock_tube_1d.toml")).parent_path().string();
      } catch (const std::exception& e) {
        std::cerr << "sphark bench stability: " << e.what() << " (--cases DIR)\n";
        return ::sphark::exit_bad_input;
      }
    }
    if (!std::filesystem::is_directory(o->cases_dir)) {
      std::cerr << "sphark bench stability: --cases " << o->cases_dir << ": not a directory\n";
      return ::sphark::exit_bad_input;
    }
    if (const int status = files->check()) return status;
    try {
      o->progress = &std::cerr;
      ::sphark::bench::check_stability_options(*o);
      const auto results = ::sphark::bench::run_stability(*o);
      std::cout << ::sphark::bench::stability_csv(results);
      return files->write(::sphark::bench::stability_csv(results), ::sphark::bench::stability_json(results))
                 ? 0
                 : ::sphark::exit_io_error;
    } catch (const std::exception& e) {
      std::cerr << "sphark bench stability: " << e.what() << "\n";
      return ::sphark::exit_bad_input;
    }
  };
}

}  // namespace sphark::cli
