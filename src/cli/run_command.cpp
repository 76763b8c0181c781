// sphark run CASE [--set KEY=VALUE]... [-o FILE] [--restart FILE [--restart-snapshot K]]
#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "options.hpp"
#include "sphark/config.hpp"
#include "sphark/run.hpp"

namespace sphark::cli {
namespace {

// The stop request of a run (RunOptions::interrupt): the last of SIGINT, SIGTERM, SIGHUP,
// SIGXCPU received. The run stops after its current step and keeps that state as a snapshot
// (docs/restart-and-failures.md "Interrupted runs"). Each handler runs once: a second signal
// of the same kind has its default action — a second Ctrl-C kills at once.
std::atomic<int> interrupt_request{0};
static_assert(std::atomic<int>::is_always_lock_free, "stored from a signal handler");
extern "C" void request_stop(int sig) { interrupt_request.store(sig, std::memory_order_relaxed); }

constexpr int stop_signals[] = {SIGINT, SIGTERM, SIGHUP, SIGXCPU};

void handle_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = request_stop;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND | SA_RESTART;  // once; system calls resume (HDF5's writes)
  for (const int sig : stop_signals) {
    struct sigaction old {};
    // A signal the parent set to be ignored (nohup's SIGHUP, a background job's SIGINT) stays ignored.
    if (sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    sigaction(sig, &sa, nullptr);
  }
}

int run_command(const std::string& case_path, const std::vector<std::string>& sets, const std::string& output,
                bool force, int threads, bool quiet, bool verbose, const std::string& restart,
                long restart_snapshot, double progress_every) {
  // On several ranks every rank meets the same error (the same case, or rank 0's files: run.cpp)
  // and rank 0 says it.
  const bool say = ::sphark::parallel::Communicator::world().is_root();
  std::error_code ec;
  if (std::filesystem::is_directory(case_path, ec)) {
    if (say) std::cerr << "sphark: " << case_path << ": is a directory, not a case file\n";
    return ::sphark::exit_bad_input;
  }
  ::sphark::Scene scene;
  try {
    scene = ::sphark::load_scene(case_path, sets);
  } catch (const ::sphark::CaseError& e) {
    if (say) std::cerr << "sphark: " << e.what() << "\n";
    return ::sphark::exit_bad_input;
  }
  ::sphark::RunOptions opt;
  opt.output = output;
  opt.overwrite = force;
  opt.case_file = case_path;
  opt.threads = threads;
  opt.verbosity = quiet ? ::sphark::Verbosity::quiet : verbose ? ::sphark::Verbosity::verbose : ::sphark::Verbosity::normal;
  opt.progress = isatty(fileno(stderr)) != 0;
  opt.progress_every = progress_every;
  opt.log = &std::cerr;
  opt.restart = restart;
  opt.restart_snapshot = restart_snapshot;
  opt.communicator = ::sphark::parallel::Communicator::world();  // MPI's under mpirun (main.cpp)
  // Open MPI's mpirun binds a rank to one core by default (up to 2 ranks): --threads N would then
  // put N threads on one core, a slowdown nothing else reports.
  cpu_set_t cpus;
  if (opt.communicator.is_mpi() && say && threads > 1 && !quiet && sched_getaffinity(0, sizeof cpus, &cpus) == 0 &&
      CPU_COUNT(&cpus) < threads)
    std::cerr << "sphark: warning: --threads " << threads << ", but mpirun lets this rank run on " << CPU_COUNT(&cpus)
              << " CPU(s) only: the threads share them. Give the rank its cores: mpirun --map-by slot:PE=" << threads
              << " (or --bind-to none)\n";
  handle_stop_signals();
  opt.interrupt = &interrupt_request;
  try {
    const auto summary = ::sphark::run(scene, opt);
    if (summary.interrupted) return ::sphark::exit_interrupted_base + summary.interrupted;
    return summary.failed ? ::sphark::exit_run_failed : ::sphark::exit_ok;
  } catch (const ::sphark::CaseError& e) {
    if (say) std::cerr << "sphark: " << e.what() << "\n";
    // A restart file whose read a stop signal ended (io/isolated_read.cpp): the run was
    // interrupted, not given a bad file.
    if (const int sig = interrupt_request.load(std::memory_order_relaxed)) return ::sphark::exit_interrupted_base + sig;
    return ::sphark::exit_bad_input;
  } catch (const std::exception& e) {
    if (say) std::cerr << "sphark: " << e.what() << "\n";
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
    std::string restart;
    long restart_snapshot = -1;
    double progress_every = 60.0;
  };
  auto o = std::make_shared<Options>();
  auto* run = app.add_subcommand("run", "Run a case file; writes FILE.h5 and FILE.xmf (ParaView).");
  run->add_option("case", o->case_path, "TOML case file (see cases/)")->required();
  run->add_option("--set", o->sets,
                  "Override a case key with a TOML value, e.g. --set particles.count=200 "
                  "--set integrator.method=arkode --set output.times=[0.1,0.3]");
  run->add_option("-o,--output", o->output, "Output HDF5 file (default: output.file of the case, else CASE.h5)");
  run->add_flag("-f,--force", o->force, "Overwrite an existing output file");
  run->add_option("--threads", o->threads, "Threads of the Rhs (0, the default: OMP_NUM_THREADS or all cores)")
      ->check(whole_number(0, max_threads));
  auto* q = run->add_flag("-q,--quiet", o->quiet, "No messages but errors");
  run->add_flag("-v,--verbose", o->verbose, "A line per step")->excludes(q);
  run->add_option("--progress-every", o->progress_every,
                  "When stderr is not a terminal (a log file): a progress line every SECONDS of wall time "
                  "(default 60; 0: none)")
      ->check(real_number(0.0, 1e9, false));
  auto* r = run->add_option("--restart", o->restart,
                            "Continue from a snapshot of an earlier output FILE (state, time, step; the physics "
                            "of CASE must be that of the case stored in FILE; its output.times may extend the run)")
               ->check(non_empty("file path"));
  run->add_option("--restart-snapshot", o->restart_snapshot,
                  "Snapshot of the --restart file to continue from: 0, 1, ... or -1 (the last, default), -2, ...")
      ->check(whole_number(-1e9, 1e9))
      ->needs(r);
  // -o "" (an unset shell variable) would otherwise quietly mean the default output file.
  run->get_option("--output")->check(non_empty("file path"));
  return [run, o]() -> int {
    if (!*run) return -1;
    return run_command(o->case_path, o->sets, o->output, o->force, o->threads, o->quiet,
                       o->verbose, o->restart, o->restart_snapshot, o->progress_every);
  };
}

}  // namespace sphark::cli
