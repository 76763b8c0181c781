// The cell list equals brute force: random particle sets in 1D/2D/3D, free and periodic
// axes, particles packed within 2h of both seams of a periodic axis (SPEC (26)).
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "sphark/neighbours/cell_list.hpp"

using namespace sphark;

namespace {

using Pairs = std::set<std::pair<std::size_t, std::size_t>>;

template <int D>
Pairs brute_force(const std::vector<double>& pos, const std::array<bool, D>& per, const std::array<double, D>& lo,
                  const std::array<double, D>& hi, double support) {
  const std::size_t n = pos.size() / D;
  Pairs p;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      double r2 = 0.0;
      for (int d = 0; d < D; ++d) {
        double dx = pos[i * D + d] - pos[j * D + d];
        if (per[d]) {
          const double L = hi[d] - lo[d];
          dx -= L * std::round(dx / L);  // minimum image
        }
        r2 += dx * dx;
      }
      if (r2 < support * support) p.insert({i, j});
    }
  return p;
}

template <int D>
Pairs cell_list(const std::vector<double>& pos, const std::array<bool, D>& per, const std::array<double, D>& lo,
                const std::array<double, D>& hi, double support) {
  CellList<D> cl;
  cl.configure(per, lo, hi, support);
  cl.build(pos.data(), pos.size() / D);
  Pairs p;
  NeighbourSegment<D> seg[CellList<D>::max_segments];
  for (std::size_t c = 0; c < cl.cell_count(); ++c) {
    const int ns = cl.neighbour_segments(c, seg);
    for (std::uint32_t k = cl.cell_begin(c); k < cl.cell_end(c); ++k)
      for (int s = 0; s < ns; ++s)
        for (std::uint32_t j = seg[s].begin; j < seg[s].end; ++j) {
          double r2 = 0.0;
          for (int d = 0; d < D; ++d) {
            const double dx = cl.coordinate(d)[k] - (cl.coordinate(d)[j] + seg[s].shift[d]);
            r2 += dx * dx;
          }
          if (r2 < support * support) {
            const auto pair = std::make_pair<std::size_t, std::size_t>(cl.order()[k], cl.order()[j]);
            BOOST_TEST_REQUIRE(!p.count(pair), "pair visited twice");
            p.insert(pair);
          }
        }
  }
  return p;
}

template <int D>
void compare(std::size_t n, std::array<bool, D> per, unsigned seed, bool crowd_seams) {
  std::mt19937_64 rng(seed);
  std::array<double, D> lo, hi;
  for (int d = 0; d < D; ++d) {
    lo[d] = -1.0 + 0.1 * d;
    hi[d] = 1.0 + 0.05 * d;
  }
  const double support = 0.35;  // ≥ 3 cells on every periodic axis (length ≥ 2)
  std::vector<double> pos(n * D);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < D; ++d) {
      double x = lo[d] + u(rng) * (hi[d] - lo[d]);
      if (crowd_seams && i % 2 == 0) {
        // Within 2h of a seam: [lo, lo + support) or [hi − support, hi).
        const double s = u(rng) * support;
        x = i % 4 == 0 ? lo[d] + s : hi[d] - s;
      }
      if (!per[d]) x = lo[d] + (x - lo[d]) * 1.7 - 0.4;  // free axes: particles beyond the box
      if (per[d] && i % 7 == 0) x += (hi[d] - lo[d]) * (i % 3 == 0 ? 1.0 : -2.0);  // unwrapped periodic positions
      pos[i * D + d] = x;
    }
  const auto expect = brute_force<D>(pos, per, lo, hi, support);
  const auto got = cell_list<D>(pos, per, lo, hi, support);
  BOOST_TEST(got.size() == expect.size());
  BOOST_TEST((got == expect));
}


// The half stencil (the one the Rhs's symmetric pair loop uses): every unordered pair {i, j},
// i ≠ j, exactly once — also with half the particles crowded within one support of a seam and
// some given at unwrapped positions (a periodic image one or two box lengths away), where the
// seam search (26) must find each pair across the seam once, from one side.
template <int D>
void compare_half(std::size_t n, std::array<bool, D> per, unsigned seed, bool crowd_seams = false) {
  std::mt19937_64 rng(seed);
  std::array<double, D> lo, hi;
  for (int d = 0; d < D; ++d) {
    lo[d] = -1.0;
    hi[d] = 1.0 + 0.3 * d;  // unequal axes: the layer axis is not always the last
  }
  const double support = 0.3;
  std::vector<double> pos(n * D);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < D; ++d) {
      double x = lo[d] + u(rng) * (hi[d] - lo[d]);
      if (crowd_seams && per[d] && i % 2 == 0) {
        const double s = u(rng) * support;
        x = i % 4 == 0 ? lo[d] + s : hi[d] - s;
      }
      if (crowd_seams && per[d] && i % 7 == 0) x += (hi[d] - lo[d]) * (i % 3 == 0 ? 1.0 : -2.0);
      pos[i * D + d] = x;
    }
  Pairs expect;
  for (const auto& [i, j] : brute_force<D>(pos, per, lo, hi, support))
    if (i < j) expect.insert({i, j});
  CellList<D> cl;
  cl.configure(per, lo, hi, support);
  cl.build(pos.data(), n, 2);
  Pairs got;
  NeighbourSegment<D> seg[CellList<D>::max_segments];
  for (std::size_t c = 0; c < cl.cell_count(); ++c) {
    const int ns = cl.half_segments(c, seg);
    BOOST_TEST_REQUIRE((ns > 0 && seg[0].begin == cl.cell_begin(c)));
    for (std::uint32_t k = cl.cell_begin(c); k < cl.cell_end(c); ++k)
      for (int s = 0; s < ns; ++s)
        for (std::uint32_t j = s == 0 ? k + 1 : seg[s].begin; j < seg[s].end; ++j) {
          double r2 = 0.0;
          for (int d = 0; d < D; ++d) {
            const double dx = cl.coordinate(d)[k] - (cl.coordinate(d)[j] + seg[s].shift[d]);
            r2 += dx * dx;
          }
          if (r2 < support * support) {
            const std::size_t a = cl.order()[k], b = cl.order()[j];
            const auto pair = std::make_pair(std::min(a, b), std::max(a, b));
            BOOST_TEST_REQUIRE(!got.count(pair), "pair visited twice");
            got.insert(pair);
          }
        }
  }
  BOOST_TEST(got.size() == expect.size());
  BOOST_TEST((got == expect));
}

}  // namespace

BOOST_AUTO_TEST_SUITE(neighbours)

BOOST_AUTO_TEST_CASE(equals_brute_force_free) {
  compare<1>(400, {false}, 1, false);
  compare<2>(600, {false, false}, 2, false);
  compare<3>(800, {false, false, false}, 3, false);
}

BOOST_AUTO_TEST_CASE(equals_brute_force_periodic_with_seam_particles) {
  compare<1>(400, {true}, 4, true);
  compare<2>(600, {true, false}, 5, true);
  compare<2>(600, {false, true}, 6, true);
  compare<2>(600, {true, true}, 7, true);
  compare<3>(900, {true, true, true}, 8, true);
  compare<3>(900, {false, true, false}, 9, true);
}

BOOST_AUTO_TEST_CASE(scattered_particles_do_not_blow_up_the_grid) {
  // Two clusters 10^6 supports apart: the grid enlarges its cells instead of allocating 10^12.
  std::vector<double> pos;
  for (int i = 0; i < 50; ++i) {
    pos.insert(pos.end(), {0.01 * i, 0.02 * i});
    pos.insert(pos.end(), {1e5 + 0.01 * i, -1e5});
  }
  const auto expect = brute_force<2>(pos, {false, false}, {0, 0}, {1, 1}, 0.1);
  const auto got = cell_list<2>(pos, {false, false}, {0, 0}, {1, 1}, 0.1);
  BOOST_TEST((got == expect));
}

BOOST_AUTO_TEST_CASE(half_stencil_visits_each_unordered_pair_once) {
  compare_half<1>(300, {false}, 21);
  compare_half<1>(300, {true}, 22);
  compare_half<2>(700, {false, false}, 23);
  compare_half<2>(700, {true, true}, 24);
  compare_half<2>(700, {false, true}, 25);
  compare_half<3>(1200, {false, false, false}, 26);
  compare_half<3>(1200, {true, true, true}, 27);
  compare_half<3>(1200, {true, false, true}, 28);
  compare_half<1>(300, {true}, 31, true);
  compare_half<2>(700, {true, true}, 32, true);
  compare_half<2>(700, {false, true}, 33, true);
  compare_half<3>(1200, {true, true, true}, 34, true);
  compare_half<3>(1200, {true, false, true}, 35, true);
}

BOOST_AUTO_TEST_CASE(too_short_periodic_axis_is_an_error) {
  CellList<1> cl;
  BOOST_CHECK_THROW(cl.configure({true}, {0.0}, {1.0}, 0.4), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
