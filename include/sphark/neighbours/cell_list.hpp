// Neighbour search: a cell list with cells of at least the kernel support (DESIGN.md
// principle 3), rebuilt in O(n) on every Rhs call by a stable counting sort.
//
// * Non-periodic axes: the grid spans the particles' bounding box, so a free boundary
//   (SPEC §2.5) needs nothing: particles that leave the nominal domain keep their
//   neighbours. If scattered particles would make the grid much larger than the particle
//   count, the cells grow (any size ≥ the support is correct, only slower): no overflow, no drop.
// * Periodic axes: the grid spans the domain [lo, hi) with an integer number ≥ 3 of cells,
//   positions are wrapped into it, and a particle in the first or last column of cells also
//   searches the opposite column with its coordinates shifted by ±L. That shift is SPEC (26):
//   |x_i − x_wall| + |x_j − x_wall'| < 2h is the pair distance measured across the seam.
//   No particle is copied.
//
// Cells are numbered with the axis that has the most cells varying slowest, so that the
// cells of one "layer" (a fixed cell coordinate along that axis) are contiguous and there are
// many layers: the symmetric pair loop of the Rhs schedules layers of cells in two colours.
//
// After build(), particles are addressed in cell order k = 0 … n−1: order()[k] is the
// original index, coordinate(d)[k] the (wrapped) coordinate, and the particles of cell c
// are k ∈ [cell_begin(c), cell_end(c)).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <omp.h>
#include <stdexcept>
#include <string>
#include <vector>

namespace sphark {

template <int D>
struct NeighbourSegment {
  std::uint32_t begin, end;   // range of cell-ordered particles
  std::array<double, D> shift;  // add to their coordinates (periodic image), 0 otherwise
};

template <int D>
class CellList {
 public:
  // Cells per particle above which non-periodic cells are enlarged (memory bound).
  static constexpr double max_cells_per_particle = 4.0;

  // The same from 3-component arrays (a scene's or PhysicsParameters' axes; the first D used).
  template <std::size_t N>
    requires(N == 3 && D < 3)
  void configure(const std::array<bool, N>& periodic, const std::array<double, N>& lo,
                 const std::array<double, N>& hi, double support) {
    std::array<bool, D> p;
    std::array<double, D> l, u;
    for (int d = 0; d < D; ++d) {
      p[d] = periodic[d];
      l[d] = lo[d];
      u[d] = hi[d];
    }
    configure(p, l, u, support);
  }

  void configure(const std::array<bool, D>& periodic, const std::array<double, D>& lo,
                 const std::array<double, D>& hi, double support) {
    periodic_ = periodic;
    lo_ = lo;
    length_ = {};
    support_ = support;
    for (int d = 0; d < D; ++d) {
      if (!periodic[d]) continue;
      length_[d] = hi[d] - lo[d];
      const double cells = std::floor(length_[d] / support);
      if (!(cells >= 3.0))
        throw std::invalid_argument(
            "periodic axis " + std::to_string(d) + " is " + std::to_string(length_[d]) +
            " long, less than 3 kernel supports (3 × " + std::to_string(support) + " = " + std::to_string(3 * support) +
            "): the minimum-image search needs at least 3 cells across a periodic axis");
      cells_[d] = static_cast<std::uint32_t>(cells);
      size_[d] = length_[d] / cells;
    }
  }

  // The extent a grid is made for: the bounding box of the particles and their count.
  struct Extent {
    std::array<double, D> lo, hi;
    std::size_t n = 0;
  };
  // A domain-decomposed run (src/parallel/domain.hpp): every rank builds from its own particles
  // and the halo copies it received, but on the grid of the whole problem (the bounding box and
  // count of all ranks' particles), so that cells, layers and slabs — and with them the order of
  // every sum — are the serial run's. Null: the grid of the particles given to build().
  void set_extent(const Extent* e) {
    has_extent_ = e != nullptr;
    if (e) extent_ = *e;
  }
  // The grid for `e` without building (the cell coordinates below then refer to it).
  void plan(const Extent& e) { grid_from(e.lo, e.hi, e.n); }
  // The cell coordinate along axis d of a position's component x on the current grid (clamped
  // to the grid, wrapped on a periodic axis), as build() assigns it.
  std::size_t cell_coordinate(int d, double x) const {
    const double f = (wrap(d, x) - lo_[d]) / size_[d];
    return static_cast<std::size_t>(std::clamp(f, 0.0, double(cells_[d] - 1)));
  }
  bool periodic(int d) const { return periodic_[d]; }
  // The lower edge of cell 0 and the cell size along axis d of the current grid.
  double cell_lower(int d) const { return lo_[d]; }
  double cell_size(int d) const { return size_[d]; }

  // Positions: n points, particle-major with stride D. The per-particle passes run on
  // `threads` threads (the result does not depend on it: the counting sort is stable and its
  // parallel form places every particle where the serial one would).
  // Without store_coordinates, coordinate() stays empty (the caller uses wrap()).
  void build(const double* pos, std::size_t n, int threads = 1, bool store_coordinates = true) {
    build(nullptr, 0, pos, n, threads, store_coordinates);
  }

  // Two sets of points, indexed one after the other: 0 … n_a − 1 from pos_a, then n_a … from
  // pos_b (the Rhs: read-only boundary particles, then the state's). Within a cell the
  // particles are in index order, or, given `key` (one distinct value per index), in key order:
  // a decomposed run's Rhs puts each particle where the serial run's index would (its key).
  void build(const double* pos_a, std::size_t n_a, const double* pos_b, std::size_t n_b, int threads = 1,
             bool store_coordinates = true, const std::int64_t* key = nullptr) {
    const std::size_t n = n_a + n_b;
    if (n > std::numeric_limits<std::uint32_t>::max())
      throw std::length_error("more particles than the cell list indexes (2^32)");
    n_ = n;
    const int nt = threads > 0 ? threads : 1;
    grid_for(pos_a, n_a, pos_b, n_b, nt);

    cell_of_.resize(n);
    std::size_t total = 1;
    for (int d = 0; d < D; ++d) total *= cells_[d];
    std::array<std::size_t, D> stride_phys;  // stride of each physical axis in the numbering
    {
      std::size_t s = 1;
      for (int a = 0; a < D; ++a) {
        stride_phys[perm_[a]] = s;
        s *= cells_[perm_[a]];
      }
    }
    std::uint32_t* cell_of = cell_of_.data();
    const auto cell_index = [&](const double* x) {
      std::size_t c = 0;
      for (int d = 0; d < D; ++d) {
        // (x − lo)/size is ≥ 0 up to rounding: clamped to the grid (which also guards rounding
        // at the upper edge, x − lo == L·(1 − ε)), then truncated — floor for values ≥ 0, and
        // no libm call in baseline x86-64 code, which has no rounding instruction.
        c += cell_coordinate(d, x[d]) * stride_phys[d];
      }
      return static_cast<std::uint32_t>(c);
    };
    for (std::size_t i = 0; i < n_a; ++i) cell_of[i] = cell_index(pos_a + i * D);
#pragma omp parallel for num_threads(nt) schedule(static)
    for (std::size_t i = 0; i < n_b; ++i) cell_of[n_a + i] = cell_index(pos_b + i * D);
    order_.resize(n);
    start_.assign(total + 1, 0);
    if (nt == 1 || n < 2 * total) {
      for (std::size_t i = 0; i < n; ++i) ++start_[cell_of[i] + 1];
      for (std::size_t c = 0; c < total; ++c) start_[c + 1] += start_[c];
      fill_.assign(start_.begin(), start_.end() - 1);
      for (std::size_t i = 0; i < n; ++i) order_[fill_[cell_of[i]]++] = static_cast<std::uint32_t>(i);
    } else {
      // The same stable counting sort on nt threads: thread t counts, then places, the
      // particles of its static chunk; its slots in cell c follow those of threads < t.
      // The order is therefore the serial one, for any thread count.
      fill_.assign(std::size_t(nt) * total, 0);
      std::uint32_t* const count = fill_.data();
#pragma omp parallel num_threads(nt)
      {
        const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
        const std::size_t i0 = n * t / std::size_t(nt), i1 = n * (t + 1) / std::size_t(nt);
        std::uint32_t* mine = count + t * total;
        for (std::size_t i = i0; i < i1; ++i) ++mine[cell_of[i]];
#pragma omp barrier
#pragma omp single
        {
          std::uint32_t k = 0;
          for (std::size_t c = 0; c < total; ++c) {
            start_[c] = k;
            for (std::size_t u = 0; u < std::size_t(nt); ++u) {
              const std::uint32_t m = count[u * total + c];
              count[u * total + c] = k;  // thread u's first slot in cell c
              k += m;
            }
          }
          start_[total] = k;
        }  // implicit barrier
        for (std::size_t i = i0; i < i1; ++i) order_[mine[cell_of[i]]++] = static_cast<std::uint32_t>(i);
      }
    }
    if (key) {
      // A few particles per cell: insertion sort of each cell's slice by key.
      std::uint32_t* order = order_.data();
      const std::uint32_t* start = start_.data();
#pragma omp parallel for num_threads(nt) schedule(static)
      for (std::size_t c = 0; c < total; ++c)
        for (std::uint32_t k = start[c] + 1; k < start[c + 1]; ++k) {
          const std::uint32_t v = order[k];
          std::uint32_t j = k;
          for (; j > start[c] && key[order[j - 1]] > key[v]; --j) order[j] = order[j - 1];
          order[j] = v;
        }
    }
    if (!store_coordinates) {
      for (auto& c : coord_) c.clear();
      return;
    }
    for (int d = 0; d < D; ++d) coord_[d].resize(n);
#pragma omp parallel for num_threads(nt) schedule(static)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order_[k];
      const double* x = i < n_a ? pos_a + i * D : pos_b + (i - n_a) * D;
      for (int d = 0; d < D; ++d) coord_[d][k] = wrap(d, x[d]);
    }
  }

  // A coordinate along axis d wrapped into a periodic axis' [lo, hi) (unchanged otherwise).
  double wrap(int d, double x) const {
    if (periodic_[d]) x -= length_[d] * std::floor((x - lo_[d]) / length_[d]);
    return x;
  }

  std::size_t size() const { return n_; }
  std::size_t cell_count() const { return start_.size() - 1; }
  std::uint32_t cell_begin(std::size_t c) const { return start_[c]; }
  std::uint32_t cell_end(std::size_t c) const { return start_[c + 1]; }
  const std::vector<std::uint32_t>& order() const { return order_; }
  const std::vector<double>& coordinate(int d) const { return coord_[d]; }
  const std::array<std::uint32_t, D>& cells() const { return cells_; }

  // Layers: the cells with one cell coordinate along the slowest axis of the numbering,
  // cells [l · cells_per_layer(), (l + 1) · cells_per_layer()). half_segments() of a cell in
  // layer l reach only layers l and l + 1 (modulo the layer count if layer_axis_periodic()).
  std::size_t layer_count() const { return cells_[perm_[D - 1]]; }
  std::size_t cells_per_layer() const { return cell_count() / layer_count(); }
  bool layer_axis_periodic() const { return periodic_[perm_[D - 1]]; }

  // The neighbour segments of cell c: at most 3^D ranges of cell-ordered particles, each
  // with the periodic shift to apply to their coordinates. Returns the count written.
  int neighbour_segments(std::size_t c, NeighbourSegment<D>* out) const { return segments<false>(c, out); }

  // Half of the stencil, for a symmetric pair loop that visits each unordered pair once:
  // the neighbour cells at a lexicographically positive offset (slowest axis most
  // significant), and the cell itself. out[0] starts at cell_begin(c) and covers the cell
  // itself (and possibly the next cell): for particle k of cell c use [k + 1, out[0].end).
  int half_segments(std::size_t c, NeighbourSegment<D>* out) const { return segments<true>(c, out); }

  static constexpr int max_segments = D == 1 ? 3 : (D == 2 ? 9 : 27);

  // The particles of the cells that the box [lo, hi] overlaps (clamped to the grid), as ranges
  // of cell-ordered particles: f(begin, end) once per row of cells along the fastest axis of the
  // numbering, rows in order. Grids without periodic axes only (no images).
  template <class F>
  void for_each_range_in_box(const std::array<double, D>& lo, const std::array<double, D>& hi, F&& f) const {
    for (int d = 0; d < D; ++d)
      if (periodic_[d]) throw std::logic_error("CellList::for_each_range_in_box: periodic axis");
    std::array<std::size_t, D> c0, c1, stride;  // per numbering axis a
    std::size_t s = 1;
    for (int a = 0; a < D; ++a) {
      c0[a] = cell_coordinate(perm_[a], lo[perm_[a]]);
      c1[a] = cell_coordinate(perm_[a], hi[perm_[a]]);
      stride[a] = s;
      s *= cells_[perm_[a]];
    }
    std::array<std::size_t, D> cc = c0;
    for (;;) {
      std::size_t first = 0;
      for (int a = 0; a < D; ++a) first += cc[a] * stride[a];
      f(start_[first], start_[first + (c1[0] - c0[0]) + 1]);
      int a = 1;
      while (a < D && ++cc[a] > c1[a]) cc[a] = c0[a], ++a;
      if (a >= D) break;
    }
  }

 private:
  template <bool Half>
  int segments(std::size_t c, NeighbourSegment<D>* out) const {
    std::array<long, D> cc;  // internal coordinates, a = 0 fastest
    std::array<std::size_t, D> stride;
    std::size_t s = 1;
    for (int a = 0; a < D; ++a) {
      const std::uint32_t nc = cells_[perm_[a]];
      cc[a] = static_cast<long>(c % nc);
      c /= nc;
      stride[a] = s;
      s *= nc;
    }
    constexpr int offsets = D == 1 ? 3 : (D == 2 ? 9 : 27);
    // Offsets in lexicographic order (slowest axis most significant): o = 13 (3D), 4 (2D),
    // 1 (1D) is the cell itself; the half stencil is it and the offsets after it.
    constexpr int self = (offsets - 1) / 2;
    int count = 0;
    for (int o = Half ? self : 0; o < offsets; ++o) {
      int oo = o;
      std::size_t cell = 0;
      std::array<double, D> shift{};
      bool skip = false;
      for (int a = 0; a < D; ++a) {
        const int off = oo % 3 - 1;
        oo /= 3;
        const int d = perm_[a];
        long j = cc[a] + off;
        if (j < 0 || j >= long(cells_[d])) {
          if (!periodic_[d]) { skip = true; break; }
          shift[d] = j < 0 ? -length_[d] : length_[d];
          j = j < 0 ? j + long(cells_[d]) : j - long(cells_[d]);
        }
        cell += std::size_t(j) * stride[a];
      }
      if (skip) continue;
      const std::uint32_t b = start_[cell], e = start_[cell + 1];
      if (b == e && !(Half && o == self)) continue;
      // Merge with the previous segment when contiguous with the same shift (a row of cells).
      if (count > 0 && out[count - 1].end == b && out[count - 1].shift == shift) {
        out[count - 1].end = e;
        continue;
      }
      out[count++] = {b, e, shift};
    }
    return count;
  }

  // Grid geometry for this build: periodic axes fixed at configure(), the others span the
  // bounding box of the particles with cells of the kernel support (enlarged if memory demands).
  void grid_for(const double* pos_a, std::size_t n_a, const double* pos, std::size_t n_b, int nt) {
    if (has_extent_) {
      grid_from(extent_.lo, extent_.hi, extent_.n);
      return;
    }
    const std::size_t n = n_a + n_b;
    std::array<double, D> bb_lo, bb_hi;
    double mn[D], mx[D];  // one parallel pass for all axes (min/max: order-independent)
    for (int d = 0; d < D; ++d) {
      mn[d] = std::numeric_limits<double>::infinity();
      mx[d] = -mn[d];
    }
    for (std::size_t i = 0; i < n_a; ++i)
      for (int d = 0; d < D; ++d) {
        mn[d] = std::min(mn[d], pos_a[i * D + d]);
        mx[d] = std::max(mx[d], pos_a[i * D + d]);
      }
#pragma omp parallel for num_threads(nt) schedule(static) reduction(min : mn[:D]) reduction(max : mx[:D])
    for (std::size_t i = 0; i < n_b; ++i)
      for (int d = 0; d < D; ++d) {
        mn[d] = std::min(mn[d], pos[i * D + d]);
        mx[d] = std::max(mx[d], pos[i * D + d]);
      }
    for (int d = 0; d < D; ++d) {
      bb_lo[d] = mn[d];
      bb_hi[d] = mx[d];
    }
    grid_from(bb_lo, bb_hi, n);
  }

  void grid_from(const std::array<double, D>& bb_lo, const std::array<double, D>& bb_hi, std::size_t n) {
    double periodic_cells = 1.0;
    for (int d = 0; d < D; ++d)
      if (periodic_[d]) periodic_cells *= cells_[d];
    double size = support_;
    const double budget = std::max(max_cells_per_particle * double(n), 64.0) / periodic_cells;
    for (;;) {
      double total = 1.0;
      for (int d = 0; d < D; ++d)
        if (!periodic_[d]) total *= std::floor((n ? bb_hi[d] - bb_lo[d] : 0.0) / size) + 1.0;
      if (total <= std::max(budget, 1.0)) break;
      size *= 1.5;
    }
    for (int d = 0; d < D; ++d) {
      if (periodic_[d]) continue;
      lo_[d] = n ? bb_lo[d] : 0.0;
      size_[d] = size;
      cells_[d] = static_cast<std::uint32_t>(std::floor((n ? bb_hi[d] - bb_lo[d] : 0.0) / size) + 1.0);
    }
    // Numbering: the axis with the most cells slowest (ties keep the last axis), the others
    // in order.
    int slow = D - 1;
    for (int d = 0; d < D; ++d)
      if (cells_[d] > cells_[slow]) slow = d;
    int a = 0;
    for (int d = 0; d < D; ++d)
      if (d != slow) perm_[a++] = d;
    perm_[D - 1] = slow;
  }

  std::array<bool, D> periodic_{};
  std::array<double, D> lo_{}, length_{}, size_{};
  std::array<std::uint32_t, D> cells_{};
  std::array<int, D> perm_{};  // numbering axis a (0 fastest) is physical axis perm_[a]
  double support_ = 0.0;
  std::size_t n_ = 0;
  bool has_extent_ = false;
  Extent extent_{};
  std::vector<std::uint32_t> start_, fill_, cell_of_, order_;
  std::array<std::vector<double>, D> coord_;
};

// Every ordered pair (i, j) of the particles the list was built from (original indices, the
// self pair included) closer than `support`: f(i, j, r²). Serial and simple, for set-up,
// diagnostics and benchmarks; the Rhs has its own loop.
template <int D, class F>
void for_each_pair(const CellList<D>& cl, double support, F&& f) {
  NeighbourSegment<D> seg[CellList<D>::max_segments];
  const auto& order = cl.order();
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
          if (r2 < support * support) f(std::size_t{order[k]}, std::size_t{order[j]}, r2);
        }
  }
}

}  // namespace sphark
