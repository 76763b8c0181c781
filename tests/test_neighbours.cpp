// The cell list equals brute force: random particle sets in 1D/2D/3D, free and periodic
// axes, particles packed within 2h of both seams of a periodic axis (SPEC (26)). And the slab
// order of the symmetric pair loops (src/hydro/pair_isa.hpp) keeps the sums' order.
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "sphark/neighbours/cell_list.hpp"
// The slab schedule of the pair loops, in a namespace of this file's own (baseline code).
#define SPHARK_KERNEL_ISA slab_order_test
#include "../src/hydro/pair_isa.hpp"
#include "../src/hydro/pair_isa_end.hpp"
#undef SPHARK_KERNEL_ISA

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

// A decomposed run (src/parallel/domain.hpp) builds each rank's list from a part of the
// particles on the grid of all of them: with set_extent, a part gets the whole set's grid —
// its cells, its numbering (the layer axis) — and every particle of the part lands in the cell
// it has in the whole set's list, whose coordinate cell_coordinate() gives beforehand.
BOOST_AUTO_TEST_CASE(an_extent_gives_a_part_the_grid_of_the_whole) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> all;
  for (int i = 0; i < 2000; ++i) all.insert(all.end(), {3.0 * u(rng), 0.5 + u(rng)});
  for (const std::array<bool, 2> wraps : {std::array<bool, 2>{false, false}, std::array<bool, 2>{false, true}}) {
    CellList<2> whole, part;
    whole.configure(wraps, {0.0, 0.5}, {3.0, 1.5}, 0.07);
    part.configure(wraps, {0.0, 0.5}, {3.0, 1.5}, 0.07);
    whole.build(all.data(), all.size() / 2);
    CellList<2>::Extent e{{all[0], all[1]}, {all[0], all[1]}, all.size() / 2};
    for (std::size_t i = 0; i < all.size() / 2; ++i)
      for (int d = 0; d < 2; ++d) {
        e.lo[d] = std::min(e.lo[d], all[2 * i + d]);
        e.hi[d] = std::max(e.hi[d], all[2 * i + d]);
      }
    // The part: the particles with x in [1, 1.4) — far from the whole set's bounding box.
    std::vector<double> some;
    std::vector<std::size_t> index;
    for (std::size_t i = 0; i < all.size() / 2; ++i)
      if (all[2 * i] >= 1.0 && all[2 * i] < 1.4) {
        some.insert(some.end(), {all[2 * i], all[2 * i + 1]});
        index.push_back(i);
      }
    part.set_extent(&e);
    part.build(some.data(), index.size());
    BOOST_TEST((part.cells() == whole.cells()));
    BOOST_TEST(part.layer_count() == whole.layer_count());
    // Cell of each particle: from the whole list's order, from the part's, and predicted.
    std::vector<std::size_t> cell_whole(all.size() / 2), cell_part(index.size());
    for (std::size_t c = 0; c < whole.cell_count(); ++c)
      for (std::uint32_t k = whole.cell_begin(c); k < whole.cell_end(c); ++k) cell_whole[whole.order()[k]] = c;
    for (std::size_t c = 0; c < part.cell_count(); ++c)
      for (std::uint32_t k = part.cell_begin(c); k < part.cell_end(c); ++k) cell_part[part.order()[k]] = c;
    std::size_t wrong = 0;
    for (std::size_t j = 0; j < index.size(); ++j) wrong += cell_part[j] != cell_whole[index[j]];
    BOOST_TEST(wrong == 0u);
    // cell_coordinate on a grid planned for the extent, without building: the cell's coordinates.
    CellList<2> plan;
    plan.configure(wraps, {0.0, 0.5}, {3.0, 1.5}, 0.07);
    plan.plan(e);
    // x has the most cells (3 / 0.07 against 1 / 0.07), so it is the slowest axis of the numbering.
    BOOST_TEST_REQUIRE(plan.cells()[0] > plan.cells()[1]);
    std::size_t off = 0;
    for (std::size_t j = 0; j < index.size(); ++j) {
      const std::size_t c = plan.cell_coordinate(1, some[2 * j + 1]) + plan.cells()[1] * plan.cell_coordinate(0, some[2 * j]);
      off += c != cell_whole[index[j]];
    }
    BOOST_TEST(off == 0u);
    // Without the extent the part gets a grid of its own.
    part.set_extent(nullptr);
    part.build(some.data(), index.size());
    BOOST_TEST((part.cells() != whole.cells()));
  }
}

// With keys, a cell lists its particles in key order (a decomposed Rhs: the serial index of each
// particle, whichever block it came from), and the cells hold the same particles as without.
BOOST_AUTO_TEST_CASE(keys_order_the_particles_within_each_cell) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> a, b;
  for (int i = 0; i < 300; ++i) a.insert(a.end(), {u(rng), u(rng)});
  for (int i = 0; i < 900; ++i) b.insert(b.end(), {u(rng), u(rng)});
  const std::size_t n = 1200;
  std::vector<std::int64_t> key(n);
  for (std::size_t i = 0; i < n; ++i) key[i] = static_cast<std::int64_t>((i * 7919) % n);  // a permutation
  for (int threads : {1, 2}) {
    CellList<2> plain, keyed;
    plain.configure({false, true}, {0.0, 0.0}, {1.0, 1.0}, 0.05);
    keyed.configure({false, true}, {0.0, 0.0}, {1.0, 1.0}, 0.05);
    plain.build(a.data(), 300, b.data(), 900, threads);
    keyed.build(a.data(), 300, b.data(), 900, threads, true, key.data());
    BOOST_TEST_REQUIRE(plain.cell_count() == keyed.cell_count());
    std::size_t unordered = 0, moved = 0, permuted = 0;
    for (std::size_t c = 0; c < keyed.cell_count(); ++c) {
      BOOST_TEST_REQUIRE(plain.cell_begin(c) == keyed.cell_begin(c));
      BOOST_TEST_REQUIRE(plain.cell_end(c) == keyed.cell_end(c));
      std::vector<std::uint32_t> p(plain.order().begin() + plain.cell_begin(c), plain.order().begin() + plain.cell_end(c));
      std::vector<std::uint32_t> k(keyed.order().begin() + keyed.cell_begin(c), keyed.order().begin() + keyed.cell_end(c));
      for (std::size_t j = 1; j < k.size(); ++j) unordered += key[k[j - 1]] > key[k[j]];
      permuted += p != k;
      std::sort(p.begin(), p.end());
      std::sort(k.begin(), k.end());
      moved += p != k;
    }
    BOOST_TEST(unordered == 0u);
    BOOST_TEST(moved == 0u);
    BOOST_TEST(permuted > 0u);  // the keys did reorder some cells (else the test shows nothing)
  }
}

// SlabPlan::order_slabs() lets each thread run its slabs as a wave (0, 2, 1, 4, 3, …) instead of
// all even slabs, a barrier, then all odd ones. It must not change any sum: every layer must
// still receive its two slabs' terms in the two-colour schedule's order (the even slab's first;
// on a periodic layer axis with an odd count the last slab, which borders slab 0, last of all),
// and no two neighbouring slabs may run at once. Checked for every split of 1–13 slabs among
// 1–4 threads, free and periodic; with one thread nothing may wait for a barrier.
BOOST_AUTO_TEST_CASE(slab_order_keeps_the_two_colour_sums_and_runs_no_neighbours_at_once) {
  using Plan = sphark::hydro::slab_order_test::SlabPlan;
  std::size_t splits = 0;
  for (const bool periodic : {false, true})
    for (std::size_t S = 1; S <= 13; ++S)
      for (std::size_t parts = 1; parts <= 4; ++parts) {
        // The old schedule's colours (its phases), written out independently of the plan.
        const bool third = periodic && S > 1 && S % 2 == 1;
        auto colour = [&](std::size_t s) { return third && s == S - 1 ? 2 : int(s % 2); };
        // Every split: cut points 0 = c_0 <= c_1 <= ... <= c_parts = S.
        std::vector<std::size_t> cut(parts + 1, 0);
        cut[parts] = S;
        for (;;) {
          Plan plan;
          plan.slabs_ = S;
          plan.part_slab_ = cut;
          plan.order_slabs(periodic);
          // When each slab runs: (stage, part, position in the part's sequence).
          std::vector<std::array<std::size_t, 3>> when(S, {9, 9, 9});
          std::size_t seen = 0;
          for (std::size_t part = 0; part < parts; ++part)
            for (int stage = 0; stage < 3; ++stage) {
              if (parts == 1) BOOST_REQUIRE(stage == 0 || plan.slabs_of(part, stage).begin() == plan.slabs_of(part, stage).end());
              std::size_t pos = 0;
              for (const std::uint32_t s : plan.slabs_of(part, stage)) {
                BOOST_REQUIRE(s < S);
                BOOST_REQUIRE(s >= cut[part] && s < cut[part + 1]);  // a part runs its own slabs
                BOOST_REQUIRE_EQUAL(when[s][0], 9u);                 // once
                BOOST_REQUIRE(stage < plan.stages_);
                when[s] = {std::size_t(stage), part, pos++};
                ++seen;
              }
            }
          BOOST_REQUIRE_EQUAL(seen, S);
          // Layer s (the first of slab s) receives slab s's terms and those of the slab below.
          for (std::size_t s = 0; s < S; ++s) {
            if (s == 0 && !(periodic && S > 1)) continue;
            const std::size_t below = s == 0 ? S - 1 : s - 1;
            const std::size_t x = colour(below) < colour(s) ? below : s, y = x == s ? below : s;
            const auto &wx = when[x], &wy = when[y];
            // No two neighbours at once: different threads only in different stages.
            BOOST_REQUIRE(wx[1] == wy[1] || wx[0] != wy[0]);
            // The lower colour first: an earlier stage, or earlier in the same thread's stage.
            BOOST_REQUIRE(wx[0] < wy[0] || (wx[0] == wy[0] && wx[1] == wy[1] && wx[2] < wy[2]));
          }
          ++splits;
          // The next split.
          std::size_t i = parts - 1;
          while (i >= 1 && cut[i] == S) --i;
          if (i == 0) break;
          ++cut[i];
          for (std::size_t k = i + 1; k < parts; ++k) cut[k] = cut[i];
        }
      }
  BOOST_TEST_MESSAGE("slab orders checked: " << splits);
  BOOST_CHECK_GT(splits, 1000u);
}

// for_each_range_in_box (the modern scheme's search for particles of an outlying h): the ranges
// it gives hold exactly the particles whose cell coordinates lie within the box's, each once,
// for random boxes (inside, straddling and beyond the grid) in 1D, 2D and 3D; a periodic grid
// is refused.
template <int D>
void compare_box(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> pos(n * D);
  for (double& x : pos) x = u(rng);
  std::array<bool, D> per{};
  std::array<double, D> lo{}, hi{};
  hi.fill(1.0);
  CellList<D> cl;
  cl.configure(per, lo, hi, 0.07);
  cl.build(pos.data(), n);
  const auto& order = cl.order();
  for (int trial = 0; trial < 40; ++trial) {
    std::array<double, D> blo, bhi;
    for (int d = 0; d < D; ++d) {
      const double c = 1.4 * u(rng) - 0.2, r = 0.3 * u(rng);
      blo[d] = c - r;
      bhi[d] = c + r;
    }
    std::vector<int> seen(n, 0);
    std::uint32_t last_end = 0;
    cl.for_each_range_in_box(blo, bhi, [&](std::uint32_t b, std::uint32_t e) {
      BOOST_REQUIRE(b <= e && e <= n);
      BOOST_REQUIRE(b >= last_end);  // ranges in cell order, disjoint
      last_end = e;
      for (std::uint32_t k = b; k < e; ++k) ++seen[order[k]];
    });
    for (std::size_t i = 0; i < n; ++i) {
      bool inside = true;
      for (int d = 0; d < D; ++d) {
        const std::size_t c = cl.cell_coordinate(d, pos[i * D + d]);
        inside = inside && c >= cl.cell_coordinate(d, blo[d]) && c <= cl.cell_coordinate(d, bhi[d]);
      }
      BOOST_REQUIRE_EQUAL(seen[i], inside ? 1 : 0);
    }
  }
}

BOOST_AUTO_TEST_CASE(box_ranges_hold_the_particles_of_the_cells_a_box_overlaps) {
  compare_box<1>(300, 51);
  compare_box<2>(800, 52);
  compare_box<3>(1500, 53);
  CellList<2> cl;
  cl.configure({true, false}, {0.0, 0.0}, {1.0, 1.0}, 0.1);
  const std::vector<double> pos = {0.5, 0.5};
  cl.build(pos.data(), 1);
  BOOST_CHECK_THROW(cl.for_each_range_in_box({0.0, 0.0}, {1.0, 1.0}, [](std::uint32_t, std::uint32_t) {}),
                    std::logic_error);
}

BOOST_AUTO_TEST_CASE(too_short_periodic_axis_is_an_error) {
  CellList<1> cl;
  BOOST_CHECK_THROW(cl.configure({true}, {0.0}, {1.0}, 0.4), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
