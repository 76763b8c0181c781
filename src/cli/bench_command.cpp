// sphark bench rhs ...
#include <algorithm>
#include <iostream>

#include "commands.hpp"
#include "options.hpp"
#include "bench/kernels.hpp"
#include "bench/rhs.hpp"
#include "sphark/run.hpp"

namespace sphark::cli {
namespace {

namespace sb = ::sphark::bench;
using ::sphark::KernelInfo;
using ::sphark::KernelKind;
using ::sphark::kernel_kinds;

// With --features: the same particles with every optional feature off ("lean": the leanest
// specialisation), each feature alone, and all together; the cost of a feature is its time
// relative to lean. "lean-again" repeats lean last, a measure of the timing noise: a scene
// with the features off runs exactly the lean specialisation (they are compile-time choices).
std::vector<sb::RhsCase> feature_cases(const sb::RhsCase& base) {
  auto lean = base;
  lean.viscosity = lean.periodic = lean.external = false;
  lean.label = "lean";
  auto visc = lean;
  visc.viscosity = true;
  visc.label = "+viscosity";
  auto per = lean;
  per.periodic = true;
  per.label = "+periodic";
  auto ext = lean;
  ext.external = true;
  ext.label = "+external";
  auto all = lean;
  all.viscosity = all.periodic = all.external = true;
  all.label = "all";
  auto again = lean;
  again.label = "lean-again";
  return {lean, visc, per, ext, all, again};
}

int bench_rhs_command(const std::vector<int>& dims, const std::vector<double>& counts, std::vector<int> threads,
                      const std::vector<KernelKind>& kernels, double h_factor, bool features, bool large, int repeats,
                      const std::vector<std::string>& schemes, const OutputFiles& files) {
  std::vector<sb::RhsResult> results;
  std::cout << sb::csv_header() << "\n";
  if (threads.empty()) threads = {1, 2};
  for (int d : dims) {
    std::vector<double> ns = counts;
    if (large && d == 2) ns.push_back(1e7);
    for (double n : ns)
      for (KernelKind k : kernels)
      for (const std::string& scheme : schemes)
      for (int t : threads) {
        sb::RhsCase c;
        c.dimension = d;
        c.n = static_cast<std::size_t>(n);
        c.threads = t;
        c.repeats = repeats;
        c.kernel = k;
        c.h_factor = h_factor;
        c.modern = scheme == "modern";
        const std::vector<sb::RhsCase> cases = features ? feature_cases(c) : std::vector<sb::RhsCase>{c};
        double lean_seconds = 0.0;
        for (const auto& cc : cases) {
          results.push_back(sb::run_rhs(cc));
          if (cc.label == "lean") lean_seconds = results.back().median_seconds;
          if (features && lean_seconds > 0.0) results.back().relative_to_lean = results.back().median_seconds / lean_seconds;
          std::cout << sb::csv_row(results.back()) << std::endl;
        }
      }
  }
  std::string csv = sb::csv_header() + "\n";
  for (const auto& r : results) csv += sb::csv_row(r) + "\n";
  return files.write(csv, sb::json(results)) ? 0 : ::sphark::exit_io_error;
}

}  // namespace

Command add_bench_rhs(CLI::App& bench) {
  struct Options {
    std::vector<int> dims{1, 2, 3}, threads;
    std::vector<double> counts{1e3, 1e4, 1e5, 1e6};
    std::vector<std::string> kernels{"cubic_spline"};
    std::vector<std::string> schemes{"paper"};
    double h_factor = 1.3;
    bool features = false, large = false;
    int repeats = 0;
    OutputFiles files;
  };
  auto o = std::make_shared<Options>();
  auto* brhs = bench.add_subcommand(
      "rhs",
      "Time the Rhs alone on perturbed lattices (median of repeated calls after warm-up): ns per particle per "
      "evaluation, ordered pair interactions per second (total and per core), the neighbour-build / pair-loop "
      "split, mean neighbours, peak memory per particle.");
  brhs->add_option("--dims", o->dims, "Dimensions (default 1 2 3)")->check(one_of({"1", "2", "3"}));
  brhs->add_option("--counts", o->counts, "Particle counts (default 1e3 1e4 1e5 1e6)")
      ->check(whole_number(1, max_particle_count));
  brhs->add_option("--threads", o->threads, "Thread counts (default 1 2)")->check(whole_number(1, max_threads));
  std::vector<std::string> kernel_names;
  for (const auto& k : kernel_kinds) kernel_names.emplace_back(k.name);
  brhs->add_option("--kernels", o->kernels, "Kernels (default cubic_spline)")->check(one_of(kernel_names));
  brhs->add_option("--schemes", o->schemes, "SPH schemes: paper (default), modern (sph.scheme = \"modern\")")
      ->check(one_of({"paper", "modern"}));
  // Below 0.5 the cell list would hold many empty cells per particle; above 10 a 3D particle has
  // tens of thousands of neighbours.
  brhs->add_option("--h-factor", o->h_factor, "h / lattice spacing (default 1.3)")->check(real_number(0.5, 10, false));
  brhs->add_flag("--features", o->features,
                 "Run each case as lean (viscosity, periodic seam, external force off), with each feature alone, "
                 "and with all; report the time relative to lean");
  brhs->add_flag("--large", o->large, "Also run 2D with 1e7 particles (about 4 GB)");
  brhs->add_option("--repeats", o->repeats, "Timed evaluations per case (default: about 1 s worth, at least 5)")
      ->check(whole_number(1, 1e5));
  add_output_files(*brhs, o->files);
  return [brhs, o]() -> int {
    if (!*brhs) return -1;
    if (const int status = o->files.check()) return status;
    std::vector<KernelKind> kernels;
    for (const auto& name : o->kernels)  // checked by one_of()
      kernels.push_back(std::find_if(kernel_kinds.begin(), kernel_kinds.end(), [&](const KernelInfo& k) {
                          return k.name == name;
                        })->kind);
    return bench_rhs_command(o->dims, o->counts, o->threads, kernels, o->h_factor, o->features, o->large, o->repeats,
                             o->schemes, o->files);
  };
}

Command add_bench_kernels(CLI::App& bench) {
  auto reference = std::make_shared<double>(1.3);
  auto* cmd = bench.add_subcommand(
      "kernels",
      "The kernels' properties per dimension: the integral of W (1: a check), the standard deviation sigma/h, the "
      "support, and the h/dx that gives each kernel the sigma of the cubic spline at --reference h/dx, with the "
      "neighbours of a square lattice at that h (CSV on stdout).");
  cmd->add_option("--reference", *reference, "h/dx of the cubic spline whose sigma the others match (default 1.3)")
      ->check(real_number(0.5, 10, false));  // as bench rhs --h-factor
  return [cmd, reference]() -> int {
    if (!*cmd) return -1;
    std::cout << sb::kernel_properties_csv(sb::kernel_properties(*reference));
    return 0;
  };
}

}  // namespace sphark::cli
