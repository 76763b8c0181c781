// sphark run CASE [--set KEY=VALUE]... [-o FILE]
#include <unistd.h>

#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "sphark/config.hpp"
#include "sphark/run.hpp"

namespace sphark::cli {
namespace {

int run_command(const std::string& case_path, const std::vector<std::string>& sets, const std::string& output,
                bool force, int threads, bool quiet, bool verbose) {
  ::sphark::Scene scene;
  try {
    scene = ::sphark::load_scene(case_path, sets);
  } catch (const ::sphark::CaseError& e) {
    std::cerr << "sphark: " << e.what() << "\n";
    return ::sphark::exit_bad_input;
  }
  ::sphark::RunOptions opt;
  opt.output = output;
  opt.overwrite = force;
  opt.threads = threads;
  opt.verbosity = quiet ? ::sphark::Verbosity::quiet : verbose ? ::sphark::Verbosity::verbose : ::sphark::Verbosity::normal;
  opt.progress = isatty(fileno(stderr)) != 0;
  opt.log = &std::cerr;
  try {
    const auto summary = ::sphark::run(scene, opt);
    return summary.failed ? ::sphark::exit_run_failed : ::sphark::exit_ok;
  } catch (const ::sphark::CaseError& e) {
    std::cerr << "sphark: " << e.what() << "\n";
    return ::sphark::exit_bad_input;
  } catch (const std::exception& e) {
    std::cerr << "sphark: " << e.what() << "\n";
    return ::sphark::exit_io_error;
  }
}

}  // namespace

Command add_run(CLI::App& app) {
  struct Options {
    std::string case_path, output;
    std::vector<std::string> sets;
    bool force = false, quiet = false, verbose = false;
    int threads = 0;
  };
  auto o = std::make_shared<Options>();
  auto* run = app.add_subcommand("run", "Run a case file; writes FILE.h5 and FILE.xmf (ParaView).");
  run->add_option("case", o->case_path, "TOML case file (see cases/)")->required();
  run->add_option("--set", o->sets,
                  "Override a case key with a TOML value, e.g. --set particles.count=200 "
                  "--set integrator.method=arkode --set output.times=[0.1,0.3]");
  run->add_option("-o,--output", o->output, "Output HDF5 file (default: output.file of the case, else CASE.h5)");
  run->add_flag("-f,--force", o->force, "Overwrite an existing output file");
  run->add_option("--threads", o->threads, "Threads of the Rhs (default: OMP_NUM_THREADS or all cores)")
      ->check(CLI::NonNegativeNumber);
  auto* q = run->add_flag("-q,--quiet", o->quiet, "No messages but errors");
  run->add_flag("-v,--verbose", o->verbose, "A line per step")->excludes(q);
  return [run, o]() -> int {
    if (!*run) return -1;
    return run_command(o->case_path, o->sets, o->output, o->force, o->threads, o->quiet, o->verbose);
  };
}

}  // namespace sphark::cli
