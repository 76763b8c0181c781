// The `sphark` command: run a case, compare an output with the exact Riemann solution.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <cstdio>
#include <iomanip>
#include <iostream>

#include "sphark/analysis/shock_tube.hpp"
#include "sphark/config.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/run.hpp"

namespace {

int run_command(const std::string& case_path, const std::vector<std::string>& sets, const std::string& output,
                bool force, int threads, bool quiet, bool verbose) {
  sphark::Scene scene;
  try {
    scene = sphark::load_scene(case_path, sets);
  } catch (const sphark::CaseError& e) {
    std::cerr << "sphark: " << e.what() << "\n";
    return sphark::exit_bad_input;
  }
  sphark::RunOptions opt;
  opt.output = output;
  opt.overwrite = force;
  opt.threads = threads;
  opt.verbosity = quiet ? sphark::Verbosity::quiet : verbose ? sphark::Verbosity::verbose : sphark::Verbosity::normal;
  opt.progress = isatty(fileno(stderr)) != 0;
  opt.log = &std::cerr;
  try {
    const auto summary = sphark::run(scene, opt);
    return summary.failed ? sphark::exit_run_failed : sphark::exit_ok;
  } catch (const sphark::CaseError& e) {
    std::cerr << "sphark: " << e.what() << "\n";
    return sphark::exit_bad_input;
  } catch (const std::exception& e) {
    std::cerr << "sphark: " << e.what() << "\n";
    return sphark::exit_io_error;
  }
}

int compare_command(const std::string& file, const std::vector<double>& window) {
  try {
    const auto out = sphark::io::read_output(file);
    const auto scene = sphark::parse_scene(out.case_text, file + ":/case");
    const auto tube = sphark::analysis::shock_tube_of(scene);
    auto [wmin, wmax] = sphark::analysis::default_window(scene, tube.x0);
    if (window.size() == 2) {
      wmin = window[0];
      wmax = window[1];
    }
    std::cout << "# " << file << ": L1 errors against the exact Riemann solution (x0 = " << tube.x0
              << ", gamma = " << tube.gamma << "), mean over particles with " << wmin << " <= x <= " << wmax << "\n";
    std::cout << "#  snapshot        time    count       L1(rho)         L1(p)         L1(u)\n";
    const int D = out.dimension;
    for (std::size_t s = 0; s < out.snapshots.size(); ++s) {
      const auto& snap = out.snapshots[s];
      const std::size_t n = snap.size();
      std::vector<double> x(n), u(n);
      for (std::size_t i = 0; i < n; ++i) {
        x[i] = snap.position[i * D];
        u[i] = snap.velocity[i * D];
      }
      const auto e = sphark::analysis::l1_errors(tube.solution, tube.x0, snap.time, x, snap.density, snap.pressure, u,
                                                 wmin, wmax);
      std::cout << std::setw(11) << s << std::setw(12) << std::setprecision(6) << snap.time << std::setw(9) << e.count
                << std::scientific << std::setprecision(5) << std::setw(14) << e.density << std::setw(14) << e.pressure
                << std::setw(14) << e.velocity << std::defaultfloat << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "sphark compare: " << e.what() << "\n";
    return sphark::exit_bad_input;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sphark " SPHARK_VERSION
               ": Smoothed Particle Hydrodynamics for compressible gas, on SUNDIALS.\n\n"
               "Example:\n"
               "  sphark run cases/shock_tube_1d.toml --set particles.count=200 --set integrator.method=arkode -o st.h5\n"
               "  sphark compare st.h5\n"};
  app.set_version_flag("--version", std::string("sphark ") + SPHARK_VERSION);
  app.require_subcommand(1);

  std::string case_path, output, file;
  std::vector<std::string> sets;
  bool force = false, quiet = false, verbose = false;
  int threads = 0;
  auto* run = app.add_subcommand("run", "Run a case file; writes FILE.h5 and FILE.xmf (ParaView).");
  run->add_option("case", case_path, "TOML case file (see cases/)")->required();
  run->add_option("--set", sets,
                  "Override a case key with a TOML value, e.g. --set particles.count=200 "
                  "--set integrator.method=arkode --set output.times=[0.1,0.3]");
  run->add_option("-o,--output", output, "Output HDF5 file (default: output.file of the case, else CASE.h5)");
  run->add_flag("-f,--force", force, "Overwrite an existing output file");
  run->add_option("--threads", threads, "Threads of the Rhs (default: OMP_NUM_THREADS or all cores)")->check(CLI::NonNegativeNumber);
  auto* q = run->add_flag("-q,--quiet", quiet, "No messages but errors");
  run->add_flag("-v,--verbose", verbose, "A line per step")->excludes(q);

  std::vector<double> window;
  auto* cmp = app.add_subcommand("compare", "L1 errors of rho, p, u of every snapshot of a shock-tube output "
                                            "against the exact Riemann solution.");
  cmp->add_option("file", file, "sphark HDF5 output")->required();
  cmp->add_option("--window", window,
                  "XMIN XMAX: particles compared (default: the middle half of the domain, [x0 - L/4, x0 + L/4])")
      ->expected(2);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : sphark::exit_bad_input;
  }
  if (*run) return run_command(case_path, sets, output, force, threads, quiet, verbose);
  if (*cmp) return compare_command(file, window);
  return sphark::exit_bad_input;
}
