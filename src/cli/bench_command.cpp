// sphark bench rhs ...
#include <fstream>
#include <iostream>

#include "commands.hpp"
#include "sphark/bench.hpp"

namespace sphark::cli {
namespace {

int bench_rhs_command(const std::vector<int>& dims, const std::vector<double>& counts, std::vector<int> threads,
                      bool features, const std::string& csv, const std::string& json) {
  std::vector<::sphark::bench::RhsResult> results;
  std::cout << ::sphark::bench::csv_header() << "\n";
  if (threads.empty()) threads = {1, 2};
  for (int d : dims)
    for (double n : counts)
      for (int t : threads) {
        std::vector<::sphark::bench::RhsCase> cases;
        ::sphark::bench::RhsCase c;
        c.dimension = d;
        c.n = static_cast<std::size_t>(n);
        c.threads = t;
        cases.push_back(c);
        if (features) {
          auto lean = c;
          lean.viscosity = false;
          cases.push_back(lean);
          auto per = c;
          per.periodic = true;
          cases.push_back(per);
        }
        for (const auto& cc : cases) {
          results.push_back(::sphark::bench::run_rhs(cc));
          std::cout << ::sphark::bench::csv_row(results.back()) << std::endl;
        }
      }
  if (!csv.empty()) {
    std::ofstream f(csv);
    f << ::sphark::bench::csv_header() << "\n";
    for (const auto& r : results) f << ::sphark::bench::csv_row(r) << "\n";
  }
  if (!json.empty()) std::ofstream(json) << ::sphark::bench::json(results);
  return 0;
}

}  // namespace

Command add_bench_rhs(CLI::App& bench) {
  struct Options {
    std::vector<int> dims{1, 2, 3}, threads;
    std::vector<double> counts{1e3, 1e4, 1e5, 1e6};
    bool features = false;
    std::string csv, json;
  };
  auto o = std::make_shared<Options>();
  auto* brhs = bench.add_subcommand("rhs", "Time the Rhs alone on perturbed lattices (median of repeated calls).");
  brhs->add_option("--dims", o->dims, "Dimensions (default 1 2 3)");
  brhs->add_option("--counts", o->counts, "Particle counts (default 1e3 1e4 1e5 1e6)");
  brhs->add_option("--threads", o->threads, "Thread counts (default 1 2)");
  brhs->add_flag("--features", o->features, "Also run each case with viscosity off and with periodic axes");
  brhs->add_option("--csv", o->csv, "Write the results as CSV");
  brhs->add_option("--json", o->json, "Write the results as JSON");
  return [brhs, o]() -> int {
    if (!*brhs) return -1;
    return bench_rhs_command(o->dims, o->counts, o->threads, o->features, o->csv, o->json);
  };
}

}  // namespace sphark::cli
