// sphark compare FILE [--window XMIN XMAX]
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "options.hpp"
#include "sphark/analysis/shock_tube.hpp"
#include "sphark/config.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/run.hpp"

namespace sphark::cli {
namespace {

int compare_command(const std::string& file, const std::vector<double>& window) {
  try {
    const auto out = ::sphark::io::read_output(file);
    const auto scene = ::sphark::parse_scene(out.case_text, file + ":/case");
    const auto tube = ::sphark::analysis::shock_tube_of(scene);
    auto [wmin, wmax] = ::sphark::analysis::default_window(scene, tube.x0);
    if (window.size() == 2) {
      wmin = window[0];
      wmax = window[1];
      // An empty window would print NaN errors with exit 0.
      const double dmin = scene.domain_min[0], dmax = scene.domain_max[0];
      const std::string head = "sphark compare: --window " + readable(wmin) + " " + readable(wmax) + ": ";
      if (!(wmin < wmax)) {
        std::cerr << head << "XMIN must be below XMAX\n";
        return ::sphark::exit_bad_input;
      }
      if (wmax < dmin || wmin > dmax) {
        std::cerr << head << "outside the domain [" << readable(dmin) << ", " << readable(dmax) << "] of " << file << "\n";
        return ::sphark::exit_bad_input;
      }
    }
    std::ostringstream rows;  // printed once every snapshot has particles in the window
    rows << "# " << file << ": L1 errors against the exact Riemann solution (x0 = " << tube.x0
         << ", gamma = " << tube.gamma << "), mean over particles with " << wmin << " <= x <= " << wmax << "\n";
    rows << "#  snapshot        time    count       L1(rho)         L1(p)         L1(u)\n";
    const int D = out.dimension;
    for (std::size_t s = 0; s < out.snapshots.size(); ++s) {
      const auto& snap = out.snapshots[s];
      const std::size_t n = snap.size();
      std::vector<double> x(n), u(n);
      for (std::size_t i = 0; i < n; ++i) {
        x[i] = snap.position[i * D];
        u[i] = snap.velocity[i * D];
      }
      const auto e = ::sphark::analysis::l1_errors(tube.solution, tube.x0, snap.time, x, snap.density, snap.pressure, u,
                                                 wmin, wmax);
      if (e.count == 0) {
        std::cerr << "sphark compare: " << (window.empty() ? "the default window " : "--window ") << readable(wmin) << " " << readable(wmax) << ": no particle of snapshot "
                  << s << " (t = " << readable(snap.time) << ") lies in it\n";
        return ::sphark::exit_bad_input;
      }
      rows << std::setw(11) << s << std::setw(12) << std::setprecision(6) << snap.time << std::setw(9) << e.count
           << std::scientific << std::setprecision(5) << std::setw(14) << e.density << std::setw(14) << e.pressure
           << std::setw(14) << e.velocity << std::defaultfloat << "\n";
    }
    std::cout << rows.str();
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "sphark compare: " << e.what() << "\n";
    return ::sphark::exit_bad_input;
  }
}

}  // namespace

Command add_compare(CLI::App& app) {
  struct Options {
    std::string file;
    std::vector<double> window;
  };
  auto o = std::make_shared<Options>();
  auto* cmp = app.add_subcommand("compare", "L1 errors of rho, p, u of every snapshot of a shock-tube output "
                                            "against the exact Riemann solution.");
  cmp->add_option("file", o->file, "sphark HDF5 output")->required();
  cmp->add_option("--window", o->window,
                  "XMIN XMAX: particles compared (default: the middle half of the domain, [x0 - L/4, x0 + L/4])")
      ->expected(2)
      ->check(finite_number());
  return [cmp, o]() -> int {
    if (!*cmp) return -1;
    return compare_command(o->file, o->window);
  };
}

}  // namespace sphark::cli
