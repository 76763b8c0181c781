// Neighbour search: a cell list with cells of at least the kernel support 2h (DESIGN.md
// principle 3), rebuilt in O(n) on every Rhs call by a stable counting sort.
//
// * Non-periodic axes: the grid spans the particles' bounding box, so a free boundary
//   (SPEC §2.5) needs nothing: particles that leave the nominal domain keep their
//   neighbours. If scattered particles would make the grid much larger than the particle
//   count, the cells grow (any size ≥ 2h is correct, only slower): no overflow, no drop.
// * Periodic axes: the grid spans the domain [lo, hi) with an integer number ≥ 3 of cells,
//   positions are wrapped into it, and a particle in the first or last column of cells also
//   searches the opposite column with its coordinates shifted by ±L. That shift is SPEC (26):
//   |x_i − x_wall| + |x_j − x_wall'| < 2h is the pair distance measured across the seam.
//   No particle is copied.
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
            " long, less than 3 kernel supports (3 × 2h = " + std::to_string(3 * support) +
            "): the minimum-image search needs at least 3 cells across a periodic axis");
      cells_[d] = static_cast<std::uint32_t>(cells);
      size_[d] = length_[d] / cells;
    }
  }

  // Positions: n points, particle-major with stride D.
  void build(const double* pos, std::size_t n) {
    if (n > std::numeric_limits<std::uint32_t>::max())
      throw std::length_error("more particles than the cell list indexes (2^32)");
    n_ = n;
    for (int d = 0; d < D; ++d) coord_[d].resize(n);
    grid_for(pos, n);

    cell_of_.resize(n);
    std::size_t total = 1;
    for (int d = 0; d < D; ++d) total *= cells_[d];
    start_.assign(total + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      std::size_t c = 0;
      for (int d = D - 1; d >= 0; --d) {
        double x = pos[i * D + d];
        if (periodic_[d]) x -= length_[d] * std::floor((x - lo_[d]) / length_[d]);
        const double f = std::floor((x - lo_[d]) / size_[d]);
        // Clamp guards rounding at the upper edge (x − lo == L·(1 − ε)).
        const auto ci = static_cast<std::uint32_t>(std::clamp(f, 0.0, double(cells_[d] - 1)));
        c = c * cells_[d] + ci;
      }
      cell_of_[i] = static_cast<std::uint32_t>(c);
      ++start_[c + 1];
    }
    for (std::size_t c = 0; c < total; ++c) start_[c + 1] += start_[c];
    order_.resize(n);
    fill_.assign(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) order_[fill_[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order_[k];
      for (int d = 0; d < D; ++d) {
        double x = pos[i * D + d];
        if (periodic_[d]) x -= length_[d] * std::floor((x - lo_[d]) / length_[d]);
        coord_[d][k] = x;
      }
    }
  }

  std::size_t size() const { return n_; }
  std::size_t cell_count() const { return start_.size() - 1; }
  std::uint32_t cell_begin(std::size_t c) const { return start_[c]; }
  std::uint32_t cell_end(std::size_t c) const { return start_[c + 1]; }
  const std::vector<std::uint32_t>& order() const { return order_; }
  const std::vector<double>& coordinate(int d) const { return coord_[d]; }
  const std::array<std::uint32_t, D>& cells() const { return cells_; }

  // The neighbour segments of cell c: at most 3^D ranges of cell-ordered particles, each
  // with the periodic shift to apply to their coordinates. Returns the count written.
  int neighbour_segments(std::size_t c, NeighbourSegment<D>* out) const {
    std::array<std::uint32_t, D> cc;
    for (int d = 0; d < D; ++d) {
      cc[d] = static_cast<std::uint32_t>(c % cells_[d]);
      c /= cells_[d];
    }
    int count = 0;
    // Iterate the 3^(D−1) rows of neighbour cells along axes 1 … D−1; along axis 0 the
    // cells cx−1 … cx+1 of a row are contiguous in memory unless the seam splits them.
    constexpr int rows = D == 1 ? 1 : (D == 2 ? 3 : 9);
    for (int r = 0; r < rows; ++r) {
      std::size_t row_base = 0;  // cell index of (0, c1, c2)
      std::array<double, D> shift{};
      bool skip = false;
      std::size_t stride = cells_[0];
      int rr = r;
      for (int d = 1; d < D; ++d) {
        const int off = rr % 3 - 1;
        rr /= 3;
        long j = long(cc[d]) + off;
        if (j < 0 || j >= long(cells_[d])) {
          if (!periodic_[d]) { skip = true; break; }
          shift[d] = j < 0 ? -length_[d] : length_[d];
          j = j < 0 ? j + long(cells_[d]) : j - long(cells_[d]);
        }
        row_base += std::size_t(j) * stride;
        stride *= cells_[d];
      }
      if (skip) continue;
      const long x0 = long(cc[0]) - 1, x1 = long(cc[0]) + 1;
      const long nx = long(cells_[0]);
      const long lo = std::max(x0, 0L), hi = std::min(x1, nx - 1);
      out[count++] = {start_[row_base + lo], start_[row_base + hi + 1], shift};
      if (periodic_[0]) {
        if (x0 < 0) {
          auto s = shift;
          s[0] = -length_[0];
          out[count++] = {start_[row_base + nx - 1], start_[row_base + nx], s};
        }
        if (x1 >= nx) {
          auto s = shift;
          s[0] = length_[0];
          out[count++] = {start_[row_base], start_[row_base + 1], s};
        }
      }
    }
    return count;
  }

  static constexpr int max_segments = D == 1 ? 3 : (D == 2 ? 9 : 27);

 private:
  // Grid geometry for this build: periodic axes fixed at configure(), the others span the
  // bounding box of the particles with cells of size 2h (enlarged if memory demands).
  void grid_for(const double* pos, std::size_t n) {
    std::array<double, D> bb_lo, bb_hi;
    bb_lo.fill(std::numeric_limits<double>::infinity());
    bb_hi.fill(-std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < n; ++i)
      for (int d = 0; d < D; ++d) {
        bb_lo[d] = std::min(bb_lo[d], pos[i * D + d]);
        bb_hi[d] = std::max(bb_hi[d], pos[i * D + d]);
      }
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
  }

  std::array<bool, D> periodic_{};
  std::array<double, D> lo_{}, length_{}, size_{};
  std::array<std::uint32_t, D> cells_{};
  double support_ = 0.0;
  std::size_t n_ = 0;
  std::vector<std::uint32_t> start_, fill_, cell_of_, order_;
  std::array<std::vector<double>, D> coord_;
};

}  // namespace sphark
