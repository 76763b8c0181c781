// Domain decomposition (src/parallel/domain.hpp).
#include "domain.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace sphark::parallel {

namespace {

using Clock = std::chrono::steady_clock;

// A rank holding more particles than this times the mean moves the cuts (issue 13: within 10%).
constexpr double imbalance_limit = 1.10;
// Steps between looks at the balance: enough Rhs evaluations for a measured time (~10 ms here).
constexpr int recut_interval = 10;
// Looks in a row out of balance before the cuts move: one is often noise on a shared machine
// (a 3-rank sound_wave_1d re-balanced at up to 99 of its looks under load, each time migrating
// and re-initialising the integrator); a real imbalance lasts.
constexpr int looks_out_of_balance = 2;

// One particle as it travels between ranks: D positions, D velocities, ρ, E, m and the key's
// bits in a double; a whole particle (migration, gather: `full`) adds the id's bits and the tag.
// A halo copy needs no more than its key: the order of its sums.
std::size_t record_size(int D, bool full) { return 2 * std::size_t(D) + (full ? 6 : 4); }

double as_bits(std::int64_t v) {
  double b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}
std::int64_t from_bits(double b) {
  std::int64_t v;
  std::memcpy(&v, &b, sizeof v);
  return v;
}

void pack(const ParticleView& p, std::size_t i, int D, bool full, std::vector<double>& out) {
  for (int d = 0; d < D; ++d) out.push_back(p.position[i * D + d]);
  for (int d = 0; d < D; ++d) out.push_back(p.velocity[i * D + d]);
  out.push_back(p.density[i]);
  out.push_back(p.energy[i]);
  out.push_back(p.mass[i]);
  out.push_back(as_bits(p.key[i]));
  if (!full) return;
  out.push_back(as_bits(p.id[i]));
  out.push_back(p.tag ? double(p.tag[i]) : 0.0);  // exact: an int32
}

void append(const double* r, int D, bool full, LocalParticles& p) {
  for (int d = 0; d < D; ++d) p.position.push_back(r[d]);
  for (int d = 0; d < D; ++d) p.velocity.push_back(r[D + d]);
  p.density.push_back(r[2 * D]);
  p.energy.push_back(r[2 * D + 1]);
  p.mass.push_back(r[2 * D + 2]);
  p.key.push_back(from_bits(r[2 * D + 3]));
  if (!full) return;
  p.id.push_back(from_bits(r[2 * D + 4]));
  p.tag.push_back(static_cast<std::int32_t>(r[2 * D + 5]));
}

void append(const ParticleView& from, std::size_t i, int D, LocalParticles& p) {
  for (int d = 0; d < D; ++d) p.position.push_back(from.position[i * D + d]);
  for (int d = 0; d < D; ++d) p.velocity.push_back(from.velocity[i * D + d]);
  p.density.push_back(from.density[i]);
  p.energy.push_back(from.energy[i]);
  p.mass.push_back(from.mass[i]);
  p.key.push_back(from.key[i]);
  p.id.push_back(from.id[i]);
  p.tag.push_back(from.tag ? from.tag[i] : 0);
}

void reserve(LocalParticles& p, std::size_t n, int D, bool full) {
  p.position.reserve(n * D);
  p.velocity.reserve(n * D);
  p.density.reserve(n);
  p.energy.reserve(n);
  p.mass.reserve(n);
  p.key.reserve(n);
  if (!full) return;
  p.id.reserve(n);
  p.tag.reserve(n);
}

// The records of `buffer` as particles in key order.
LocalParticles sorted_records(const std::vector<double>& buffer, int D, bool full) {
  const std::size_t rs = record_size(D, full), n = buffer.size() / rs;
  std::vector<std::int64_t> keys(n);
  for (std::size_t k = 0; k < n; ++k) keys[k] = from_bits(buffer[k * rs + 2 * D + 3]);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return keys[a] < keys[b]; });
  LocalParticles p;
  reserve(p, n, D, full);
  for (std::size_t k : order) append(&buffer[k * rs], D, full, p);
  return p;
}

// `own` and `other` (whole particles, each in key order, no key in both) merged into m in key
// order, as runs of own particles between the others, each run copied whole.
void merge(const LocalParticles& own, const LocalParticles& other, int D, LocalParticles& m) {
  const std::size_t n = own.size() + other.size();
  m.position.resize(n * D);
  m.velocity.resize(n * D);
  m.density.resize(n);
  m.energy.resize(n);
  m.mass.resize(n);
  m.key.resize(n);
  m.id.resize(n);
  m.tag.resize(n);
  auto copy = [&](const LocalParticles& from, std::size_t begin, std::size_t end, std::size_t to) {
    std::copy(from.position.begin() + begin * D, from.position.begin() + end * D, m.position.begin() + to * D);
    std::copy(from.velocity.begin() + begin * D, from.velocity.begin() + end * D, m.velocity.begin() + to * D);
    std::copy(from.density.begin() + begin, from.density.begin() + end, m.density.begin() + to);
    std::copy(from.energy.begin() + begin, from.energy.begin() + end, m.energy.begin() + to);
    std::copy(from.mass.begin() + begin, from.mass.begin() + end, m.mass.begin() + to);
    std::copy(from.key.begin() + begin, from.key.begin() + end, m.key.begin() + to);
    std::copy(from.id.begin() + begin, from.id.begin() + end, m.id.begin() + to);
    std::copy(from.tag.begin() + begin, from.tag.begin() + end, m.tag.begin() + to);
  };
  std::size_t i = 0, k = 0;  // next own particle, next merged slot
  for (std::size_t j = 0; j <= other.size(); ++j) {
    // Own particles before particle j of the others (all that are left after the last).
    const std::size_t end =
        j < other.size()
            ? static_cast<std::size_t>(std::lower_bound(own.key.begin() + i, own.key.end(), other.key[j]) - own.key.begin())
            : own.size();
    copy(own, i, end, k);
    k += end - i;
    i = end;
    if (j == other.size()) break;
    copy(other, j, j + 1, k++);
  }
}

// The least coordinate of n points (D per point) along each axis in box[0 … D), the negated
// largest in box[D … 2D) (a minimum too, for the one reduction over the ranks): min and max are
// exact in any order, so one pass per axis that vectorises (+inf when n = 0).
template <int D>
void bounding_box(const double* p, std::size_t n, double* box) {
  for (int d = 0; d < D; ++d) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
#pragma omp simd reduction(min : lo) reduction(max : hi)
    for (std::size_t i = 0; i < n; ++i) {
      lo = std::min(lo, p[i * D + d]);
      hi = std::max(hi, p[i * D + d]);
    }
    box[d] = lo;
    box[D + d] = -hi;
  }
}

bool in_key_order(const ParticleView& p) {
  for (std::size_t i = 1; i < p.n; ++i)
    if (!(p.key[i - 1] < p.key[i])) return false;
  return true;
}

}  // namespace

ParticleView ParticleView::of(const LocalParticles& p) {
  return ParticleView{p.position.data(), p.velocity.data(), p.density.data(), p.energy.data(), p.mass.data(),
                      p.key.data(),      p.id.data(),       p.tag.empty() ? nullptr : p.tag.data(), p.size()};
}

LocalParticles to_particles(const ParticleView& v, int D) {
  LocalParticles p;
  reserve(p, v.n, D, true);
  for (std::size_t i = 0; i < v.n; ++i) append(v, i, D, p);
  return p;
}

#ifdef SPHARK_HAVE_MPI

namespace {

int as_count(std::size_t n) {
  if (n > static_cast<std::size_t>(INT_MAX))
    throw std::length_error("domain decomposition: more than 2^31 values in one message (run on more ranks)");
  return static_cast<int>(n);
}

// Every rank's send[q] to rank q; what this rank received, concatenated in rank order.
std::vector<double> all_to_all(const Communicator& comm, const std::vector<std::vector<double>>& send,
                               long long& bytes_sent) {
  const int P = comm.size();
  std::vector<int> scount(P), rcount(P), sdispl(P + 1, 0), rdispl(P + 1, 0);
  for (int q = 0; q < P; ++q) {
    scount[q] = as_count(send[q].size());
    sdispl[q + 1] = sdispl[q] + scount[q];
    bytes_sent += static_cast<long long>(send[q].size() * sizeof(double));
  }
  MPI_Alltoall(scount.data(), 1, MPI_INT, rcount.data(), 1, MPI_INT, comm.mpi_comm());
  for (int q = 0; q < P; ++q) rdispl[q + 1] = rdispl[q] + rcount[q];
  std::vector<double> sbuf(static_cast<std::size_t>(sdispl[P])), rbuf(static_cast<std::size_t>(rdispl[P]));
  for (int q = 0; q < P; ++q) std::copy(send[q].begin(), send[q].end(), sbuf.begin() + sdispl[q]);
  MPI_Alltoallv(sbuf.data(), scount.data(), sdispl.data(), MPI_DOUBLE, rbuf.data(), rcount.data(), rdispl.data(),
                MPI_DOUBLE, comm.mpi_comm());
  return rbuf;
}

}  // namespace

Domain::Domain(Communicator comm, int dimension, std::array<bool, 3> wraps, std::array<double, 3> domain_min,
               std::array<double, 3> domain_max, double support)
    : comm_(comm), dimension_(dimension), wraps_(wraps), lo_(domain_min), hi_(domain_max), support_(support) {
  if (!comm_.is_mpi()) throw std::invalid_argument("Domain: an MPI communicator is needed");
  if (dimension < 1 || dimension > 3) throw std::invalid_argument("Domain: dimension must be 1, 2 or 3");
  // Slabs across the longest axis of the domain: the most room for cuts, the fewest halo copies.
  for (int d = 1; d < dimension; ++d)
    if (hi_[d] - lo_[d] > hi_[axis_] - lo_[axis_]) axis_ = d;
  // The Rhs's grid (src/hydro/pair_traversal.hpp configures its own the same way).
  if (dimension == 1) grid1_.configure(wraps_, lo_, hi_, support_);
  if (dimension == 2) grid2_.configure(wraps_, lo_, hi_, support_);
  if (dimension == 3) grid3_.configure(std::array<bool, 3>(wraps_), lo_, hi_, support_);
}

int Domain::owner(double x) const {
  if (wraps_[axis_]) {
    const double L = hi_[axis_] - lo_[axis_];
    x -= L * std::floor((x - lo_[axis_]) / L);
  }
  // cuts_[q] <= x < cuts_[q + 1]; cuts_[0] = −inf, cuts_[P] = +inf.
  const auto it = std::upper_bound(cuts_.begin() + 1, cuts_.end() - 1, x);
  return static_cast<int>(it - (cuts_.begin() + 1));
}

// The cuts at the weighted quantiles of n items in order along the axis: item k weighs w(k), and
// the cut above the first k items is at(k); rank q gets the items whose cumulative weight lies
// in [q W/P, (q + 1) W/P).
template <class Weight, class At>
void Domain::place_cuts(std::size_t n, Weight w, At at) {
  const int P = comm_.size();
  double total = 0.0;
  for (std::size_t k = 0; k < n; ++k) total += w(k);
  cuts_.assign(static_cast<std::size_t>(P) + 1, 0.0);
  cuts_.front() = -std::numeric_limits<double>::infinity();
  cuts_.back() = std::numeric_limits<double>::infinity();
  double acc = 0.0;
  std::size_t k = 0;
  for (int q = 1; q < P; ++q) {
    const double target = total * double(q) / double(P);
    while (k < n && acc + w(k) <= target) acc += w(k++);
    cuts_[q] = std::max(at(k), cuts_[q - 1]);
  }
}

// Cuts at the weighted quantiles of the coordinates (along axis_, wrapped; weights empty: 1
// each): rank q gets the particles whose cumulative weight, in order of the coordinate, lies in
// [q W/P, (q + 1) W/P). Ties go up, so a lattice column stays on one rank.
void Domain::cut(std::vector<double> xs, const std::vector<double>& weights) {
  if (wraps_[axis_]) {
    const double L = hi_[axis_] - lo_[axis_];
    for (double& x : xs) x -= L * std::floor((x - lo_[axis_]) / L);
  }
  const std::size_t n = xs.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return xs[a] < xs[b]; });
  place_cuts(
      n, [&](std::size_t k) { return weights.empty() ? 1.0 : weights[order[k]]; },
      [&](std::size_t k) {
        return n == 0 ? 0.0 : k == 0 ? xs[order[0]] : k == n ? xs[order[n - 1]] : 0.5 * (xs[order[k - 1]] + xs[order[k]]);
      });
}

// New cuts from the particles where they are: every rank adds its particles' weights (its
// work per particle) into one histogram of the axis — bins of the span of all ranks' particles
// (the domain's on a periodic axis) —, summed over the ranks; the cuts go to the bin edges
// where the cumulative weight crosses q W/P. O(bins) per rank whatever the particle count (the
// exact quantiles of decompose() would gather every particle's coordinate on every rank). Bins:
// 256 per rank, at most 2^20 — a cut then lies within 1/256 of a mean slab of its quantile;
// the particles of one bin, like a lattice column, stay together.
void Domain::recut_by_histogram(const ParticleView& own, double weight) {
  const int D = dimension_, P = comm_.size();
  const double L = hi_[axis_] - lo_[axis_];
  auto wrapped = [&](double x) { return wraps_[axis_] ? x - L * std::floor((x - lo_[axis_]) / L) : x; };
  double span[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (std::size_t i = 0; i < own.n; ++i) {
    const double x = wrapped(own.position[i * D + axis_]);
    span[0] = std::min(span[0], x);
    span[1] = std::min(span[1], -x);
  }
  MPI_Allreduce(MPI_IN_PLACE, span, 2, MPI_DOUBLE, MPI_MIN, comm_.mpi_comm());
  const double a = wraps_[axis_] ? lo_[axis_] : span[0], b = wraps_[axis_] ? hi_[axis_] : -span[1];
  if (!(b > a)) return;  // every particle at one coordinate (or none): the cuts stay
  const std::size_t bins = std::min<std::size_t>(std::size_t(256) * std::size_t(P), std::size_t(1) << 20);
  const double width = (b - a) / double(bins);
  std::vector<double> h(bins, 0.0);
  for (std::size_t i = 0; i < own.n; ++i) {
    const double f = (wrapped(own.position[i * D + axis_]) - a) / width;
    h[static_cast<std::size_t>(std::clamp(f, 0.0, double(bins - 1)))] += weight;
  }
  MPI_Allreduce(MPI_IN_PLACE, h.data(), static_cast<int>(bins), MPI_DOUBLE, MPI_SUM, comm_.mpi_comm());
  double total = 0.0;
  for (const double v : h) total += v;
  if (!(total > 0.0)) return;
  // The edge after bin k − 1; the last bin's upper edge is b (its particles, clamped into it,
  // stay below the cut).
  place_cuts(
      bins, [&](std::size_t k) { return h[k]; },
      [&](std::size_t k) { return k == bins ? std::numeric_limits<double>::infinity() : a + width * double(k); });
}

LocalParticles Domain::decompose(const ParticleView& all) {
  if (!in_key_order(all)) throw std::invalid_argument("Domain::decompose: the particles are not in key order");
  const int D = dimension_;
  std::vector<double> xs(all.n);
  for (std::size_t i = 0; i < all.n; ++i) xs[i] = all.position[i * D + axis_];
  cut(xs, {});
  LocalParticles mine;
  for (std::size_t i = 0; i < all.n; ++i)
    if (owner(all.position[i * D + axis_]) == comm_.rank()) append(all, i, D, mine);
  return mine;
}

template <int D>
CellList<D>& Domain::grid() {
  if constexpr (D == 1) return grid1_;
  else if constexpr (D == 2) return grid2_;
  else return grid3_;
}

// This rank's span along the axis, of its particles and the `reach` points: on a periodic axis
// an arc of the ring of cells (its cells are the domain's, known before the extent), else the
// least and largest coordinate (the cells follow from the extent, monotonically). Empty:
// (+inf, −inf). The arc runs from the least to the largest cell offset from the cell at the
// centre of the rank's slab, each offset taken in (−na/2, na/2]: it holds every cell of the
// rank's particles whatever the centre, and is the shortest when they lie within half the ring
// around it — as they do, a particle living at most a support past its slab (migrate()). (The
// least and largest cell index instead span the whole ring for a slab with a particle just past
// the seam: a re-entered particle, or one drifting across a periodic side, made every other
// rank send this one all its particles.)
template <int D>
void Domain::local_range(const ParticleView& own, std::span<const double> reach, const double* box, double range[2]) {
  CellList<D>& g = grid<D>();
  const bool periodic = g.periodic(axis_);
  range[0] = std::numeric_limits<double>::infinity();
  range[1] = -range[0];
  if (!periodic) {  // the particles' from their bounding box (box: least, then −largest), the reach points'
    range[0] = own.n ? box[axis_] : range[0];
    range[1] = own.n ? -box[D + axis_] : range[1];
    for (const double x : reach) {
      range[0] = std::min(range[0], x);
      range[1] = std::max(range[1], x);
    }
    return;
  }
  const int q = comm_.rank();
  const double a = std::max(cuts_[q], lo_[axis_]), b = std::min(cuts_[q + 1], hi_[axis_]);
  const auto centre = static_cast<long long>(g.cell_coordinate(axis_, a <= b ? 0.5 * (a + b) : a));
  const auto na = static_cast<long long>(g.cells()[axis_]);
  auto add = [&](double x) {
    long long o = ((static_cast<long long>(g.cell_coordinate(axis_, x)) - centre) % na + na) % na;  // [0, na)
    if (2 * o > na) o -= na;
    range[0] = std::min(range[0], double(centre + o));
    range[1] = std::max(range[1], double(centre + o));
  };
  for (std::size_t i = 0; i < own.n; ++i) add(own.position[i * D + axis_]);
  for (const double x : reach) add(x);
}

// The halo copies for each rank, on the grid of combined_'s extent: `starts` holds every rank's
// record of exchange() (stride `stride`), its span along the axis at offsets 4 + 2D and 5 + 2D.
template <int D>
void Domain::halo_ranges(const ParticleView& own, const std::vector<double>& starts, std::size_t stride,
                         std::vector<std::vector<double>>& send) {
  CellList<D>& g = grid<D>();
  typename CellList<D>::Extent e;
  for (int d = 0; d < D; ++d) {
    e.lo[d] = combined_.extent_lo[d];
    e.hi[d] = combined_.extent_hi[d];
  }
  e.n = combined_.extent_n;
  g.plan(e);
  const long long na = g.cells()[axis_];
  const bool periodic = g.periodic(axis_);
  const int P = comm_.size(), me = comm_.rank();
  // Every rank's cells along the axis: [first, last], empty if first > last.
  std::vector<long long> ranges(2 * static_cast<std::size_t>(P));
  for (int q = 0; q < P; ++q) {
    const double lo = starts[q * stride + 4 + 2 * D], hi = starts[q * stride + 5 + 2 * D];
    if (!(lo <= hi)) {
      ranges[2 * q] = LLONG_MAX;
      ranges[2 * q + 1] = LLONG_MIN;
    } else if (periodic) {
      ranges[2 * q] = static_cast<long long>(lo);
      ranges[2 * q + 1] = static_cast<long long>(hi);
    } else {
      ranges[2 * q] = static_cast<long long>(g.cell_coordinate(axis_, lo));
      ranges[2 * q + 1] = static_cast<long long>(g.cell_coordinate(axis_, hi));
    }
  }
  const long long range[2] = {ranges[2 * me], ranges[2 * me + 1]};
  const std::size_t n = own.n;
  auto cell = [&](std::size_t i) { return static_cast<long long>(g.cell_coordinate(axis_, own.position[i * D + axis_])); };
  // Rank q needs a copy of every particle in a cell next to, or in, a cell holding one of its
  // own: along the axis, cells [first − 1, last + 1] (modulo the count on a periodic axis).
  auto in_band = [&](long long cell_a, long long first, long long last) {
    return periodic ? last - first + 1 >= na || ((cell_a - first) % na + na) % na <= last - first
                    : cell_a >= first && cell_a <= last;
  };
  for (int q = 0; q < P; ++q) {
    send[q].clear();
    if (q == me || ranges[2 * q] > ranges[2 * q + 1] || n == 0) continue;  // itself, or no particles
    const long long first = ranges[2 * q] - 1, last = ranges[2 * q + 1] + 1;
    // A rank whose band misses this rank's cells gets nothing, without a look at the particles
    // (the test is O(P), the pass over the particles only for the neighbours: slabs have two).
    bool meets = first <= range[1] && last >= range[0];
    if (periodic) {  // two arcs of the ring of na cells meet if either starts inside the other
      const long long lb = last - first + 1, lm = range[1] - range[0] + 1;
      auto mod = [na](long long v) { return (v % na + na) % na; };
      meets = lb >= na || lm >= na || mod(range[0] - first) < lb || mod(first - range[0]) < lm;
    }
    if (!meets) continue;
    if (periodic) {
      for (std::size_t i = 0; i < n; ++i)
        if (in_band(cell(i), first, last)) pack(own, i, D, false, send[q]);
      continue;
    }
    // Along an open axis the band is an interval of coordinates: a comparison with it widened
    // by a cell on each side passes every particle of the band (and a few more, which the cell
    // test then drops), so the division of the cell test is made for those only.
    const double lo = g.cell_lower(axis_), size = g.cell_size(axis_);
    const double xa = first <= 0 ? -std::numeric_limits<double>::infinity() : lo + double(first - 1) * size;
    const double xb = last + 2 >= na ? std::numeric_limits<double>::infinity() : lo + double(last + 2) * size;
    for (std::size_t i = 0; i < n; ++i) {
      const double x = own.position[i * D + axis_];
      if (x >= xa && x <= xb && in_band(cell(i), first, last)) pack(own, i, D, false, send[q]);
    }
  }
}

int Domain::agreed(const std::vector<double>& all, std::size_t stride, std::optional<RhsFailure>& failure) const {
  const int P = comm_.size();
  int result = 0, from = -1;
  for (int q = 0; q < P; ++q) {
    const double f = all[q * stride];
    if (f == 0.0) continue;
    if (f < 0 && result >= 0) result = -1;
    if (f > 0 && result == 0) result = 1;
    if (from < 0 || all[q * stride + 1] < all[from * stride + 1]) from = q;
  }
  if (result == 0) return 0;
  std::string reason = failure ? failure->reason : std::string();
  double time = failure ? failure->time : 0.0;
  comm_.broadcast(reason, from);
  comm_.broadcast(std::span<double>(&time, 1), from);
  const double named = all[from * stride + 2];
  failure = RhsFailure{time, named < 0.0 ? -1 : static_cast<std::int64_t>(named), reason};
  return result;
}

namespace {
// A rank's (flag, order, id) for agreed(): the failing particle's place in the serial check
// (`order`, or its id, or +inf when none is named) and its id (−1: none). Exact below 2^53.
void failure_record(int flag, const std::optional<RhsFailure>& failure, long long order, double* r) {
  const double id = failure && failure->particle_id >= 0 ? double(failure->particle_id) : -1.0;
  r[0] = double(flag);
  r[1] = flag == 0 ? std::numeric_limits<double>::infinity()
         : order >= 0 ? double(order)
         : id >= 0.0  ? id
                      : std::numeric_limits<double>::max();
  r[2] = id;
}
}  // namespace

int Domain::exchange(const ParticleView& own, const double* fixed, std::size_t n_fixed, std::span<const double> reach,
                     int flag, std::optional<RhsFailure>& failure, long long order) {
  const auto t0 = Clock::now();
  const int D = dimension_, P = comm_.size();
  Combined& c = combined_;
  // One collective: every rank's check of its state (flag, order, id), and for the grid of all
  // ranks' particles their bounding box (min and max are exact: the serial run's bits) and
  // count, and the rank's span along the axis (halo_ranges).
  const std::size_t stride = 6 + 2 * static_cast<std::size_t>(D);
  std::vector<double> mine(stride, std::numeric_limits<double>::infinity()), all(stride * static_cast<std::size_t>(P));
  failure_record(flag, failure, order, mine.data());
  double* box = mine.data() + 3;
  if (D == 1) bounding_box<1>(own.position, own.n, box);
  if (D == 2) bounding_box<2>(own.position, own.n, box);
  if (D == 3) bounding_box<3>(own.position, own.n, box);
  box[2 * D] = double(own.n);  // exact below 2^53
  if (D == 1) local_range<1>(own, reach, box, box + 2 * D + 1);
  if (D == 2) local_range<2>(own, reach, box, box + 2 * D + 1);
  if (D == 3) local_range<3>(own, reach, box, box + 2 * D + 1);
  MPI_Allgather(mine.data(), static_cast<int>(stride), MPI_DOUBLE, all.data(), static_cast<int>(stride), MPI_DOUBLE,
                comm_.mpi_comm());
  if (const int agreed_flag = agreed(all, stride, failure); agreed_flag != 0) {
    stats_.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    return agreed_flag;
  }
  double lo_hi[6], n_all = 0.0;
  for (int d = 0; d < 2 * D; ++d) lo_hi[d] = std::numeric_limits<double>::infinity();
  for (int q = 0; q < P; ++q) {
    for (int d = 0; d < 2 * D; ++d) lo_hi[d] = std::min(lo_hi[d], all[q * stride + 3 + d]);
    n_all += all[q * stride + 3 + 2 * D];
  }
  for (std::size_t i = 0; i < n_fixed; ++i)
    for (int d = 0; d < D; ++d) {
      lo_hi[d] = std::min(lo_hi[d], fixed[i * D + d]);
      lo_hi[D + d] = std::min(lo_hi[D + d], -fixed[i * D + d]);
    }
  n_all += double(n_fixed);
  for (int d = 0; d < D; ++d) {
    c.extent_lo[d] = lo_hi[d];
    c.extent_hi[d] = -lo_hi[D + d];
  }
  c.extent_n = static_cast<std::size_t>(n_all);

  send_.resize(static_cast<std::size_t>(P));
  if (D == 1) halo_ranges<1>(own, all, stride, send_);
  if (D == 2) halo_ranges<2>(own, all, stride, send_);
  if (D == 3) halo_ranges<3>(own, all, stride, send_);
  const std::vector<double> received = all_to_all(comm_, send_, stats_.bytes_sent);
  c.copies = sorted_records(received, D, false);
  ++stats_.evaluations;
  stats_.halo_particles += static_cast<long long>(c.copies.size());
  stats_.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  return 0;
}

int Domain::finish(int flag, std::optional<RhsFailure>& failure, StepLimits& limits) {
  const auto t0 = Clock::now();
  const int P = comm_.size();
  constexpr std::size_t stride = 5;
  double mine[stride];
  failure_record(flag, failure, -1, mine);
  mine[3] = limits.force_dt;
  mine[4] = limits.signal_dt;
  std::vector<double> all(stride * static_cast<std::size_t>(P));
  MPI_Allgather(mine, static_cast<int>(stride), MPI_DOUBLE, all.data(), static_cast<int>(stride), MPI_DOUBLE,
                comm_.mpi_comm());
  const int result = agreed(all, stride, failure);
  if (result == 0) {  // minima: exact in any order
    for (int q = 0; q < P; ++q) {
      limits.force_dt = std::min(limits.force_dt, all[q * stride + 3]);
      limits.signal_dt = std::min(limits.signal_dt, all[q * stride + 4]);
    }
  }
  stats_.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

std::vector<double> Domain::all_gather(std::span<const double> mine) const {
  const int P = comm_.size();
  const int m = as_count(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(P)), displs(static_cast<std::size_t>(P) + 1, 0);
  MPI_Allgather(&m, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_.mpi_comm());
  for (int q = 0; q < P; ++q) displs[q + 1] = displs[q] + counts[q];
  std::vector<double> all(static_cast<std::size_t>(displs[P]));
  if (displs[P] == 0) return all;  // every rank knows: nothing to send
  MPI_Allgatherv(mine.data(), m, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, comm_.mpi_comm());
  return all;
}

double Domain::imbalance(double local) const {
  const int P = comm_.size();
  std::vector<double> all(static_cast<std::size_t>(P));
  MPI_Allgather(&local, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, comm_.mpi_comm());
  const double total = std::accumulate(all.begin(), all.end(), 0.0);
  const double most = *std::max_element(all.begin(), all.end());
  return total > 0 ? most * P / total : 1.0;
}

std::optional<LocalParticles> Domain::migrate(const ParticleView& own) {
  const auto t0 = Clock::now();
  const int D = dimension_, P = comm_.size(), me = comm_.rank();
  // Every recut_interval calls: the ranks' Rhs work since the last look (measured seconds, not
  // counts: a shocked region has twice the neighbours per particle). Out of balance by more
  // than imbalance_limit at looks_out_of_balance looks in a row: new cuts at the quantiles of every particle weighted by its rank's
  // work per particle (a histogram summed over the ranks), then the particles move.
  bool recut = false;
  if (++calls_since_recut_ >= recut_interval) {
    calls_since_recut_ = 0;
    const double work = work_since_recut_;
    work_since_recut_ = 0.0;
    std::vector<double> works(static_cast<std::size_t>(P));
    MPI_Allgather(&work, 1, MPI_DOUBLE, works.data(), 1, MPI_DOUBLE, comm_.mpi_comm());
    const double mean = std::accumulate(works.begin(), works.end(), 0.0) / P;
    const bool out_of_balance = mean > 0.0 && *std::max_element(works.begin(), works.end()) > imbalance_limit * mean;
    looks_out_of_balance_ = out_of_balance ? looks_out_of_balance_ + 1 : 0;  // the same on every rank
    if (looks_out_of_balance_ >= looks_out_of_balance) {
      looks_out_of_balance_ = 0;
      recut = true;
      recut_by_histogram(own, own.n ? work / double(own.n) : 0.0);
      ++stats_.rebalances;
    }
  }
  // A particle may stay with a rank past its cut: the halo follows the cells its particles are
  // in (exchange()), so the results do not depend on where a particle lives. Particles move
  // when one is a kernel support past its rank's slab (or the cuts moved): rarely, because every
  // move re-initialises the integrator (an adaptive one restarts its step-size history, CVODE
  // its order).
  long long far = recut ? 1 : 0, moving = 0;
  for (std::size_t i = 0; i < own.n; ++i) {
    const double x = own.position[i * D + axis_];
    if (owner(x) == me) continue;
    ++moving;
    if (owner(x - support_) != me && owner(x + support_) != me) ++far;
  }
  MPI_Allreduce(MPI_IN_PLACE, &far, 1, MPI_LONG_LONG, MPI_SUM, comm_.mpi_comm());
  if (far == 0) {
    stats_.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    return std::nullopt;
  }
  std::vector<std::vector<double>> send(static_cast<std::size_t>(P));
  LocalParticles stay;
  reserve(stay, own.n, D, true);
  for (std::size_t i = 0; i < own.n; ++i) {
    const int q = owner(own.position[i * D + axis_]);
    if (q == me) append(own, i, D, stay);
    else pack(own, i, D, true, send[q]);
  }
  MPI_Allreduce(MPI_IN_PLACE, &moving, 1, MPI_LONG_LONG, MPI_SUM, comm_.mpi_comm());
  long long bytes = 0;
  const std::vector<double> received = all_to_all(comm_, send, bytes);
  const LocalParticles arrived = sorted_records(received, D, true);
  LocalParticles next;
  merge(stay, arrived, D, next);
  ++stats_.migrations;
  stats_.migrated_particles += moving;
  stats_.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  return next;
}

LocalParticles Domain::key_block(const ParticleView& own) const {
  const int D = dimension_, P = comm_.size(), me = comm_.rank();
  const auto K = static_cast<std::int64_t>(comm_.sum(static_cast<long long>(own.n)));
  // Block q's first key; the owner of key k is the last q whose block starts at or before k.
  std::vector<std::int64_t> first(static_cast<std::size_t>(P) + 1);
  for (int q = 0; q <= P; ++q) first[q] = K * q / P;
  const auto block_of = [&](std::int64_t key) {
    return static_cast<int>(std::upper_bound(first.begin(), first.end(), key) - first.begin() - 1);
  };
  // A rank's particles are in key order (decompose, migrate and the flow boundaries keep them
  // so), and so are those that stay. Most are in their own rank's block (slabs cut the serial
  // order into runs): they stay, copied; the others are packed by destination, each buffer
  // sized first.
  if (comm_.min(in_key_order(own) ? 1.0 : 0.0) == 0.0)  // every rank's answer: all throw, none waits
    throw std::logic_error("Domain::key_block: the particles of some rank are not in key order");
  std::vector<int> dest(own.n);
  std::vector<std::size_t> count(static_cast<std::size_t>(P), 0);
  for (std::size_t i = 0; i < own.n; ++i) ++count[static_cast<std::size_t>(dest[i] = block_of(own.key[i]))];
  std::vector<std::vector<double>> send(static_cast<std::size_t>(P));
  for (int q = 0; q < P; ++q)
    if (q != me) send[q].reserve(count[q] * record_size(D, true));
  LocalParticles stay;
  reserve(stay, count[me], D, true);
  for (std::size_t i = 0; i < own.n; ++i) {
    if (dest[i] == me) append(own, i, D, stay);
    else pack(own, i, D, true, send[dest[i]]);
  }
  long long bytes = 0;
  const LocalParticles arrived = sorted_records(all_to_all(comm_, send, bytes), D, true);
  LocalParticles block;
  merge(stay, arrived, D, block);
  return block;
}

#else  // built without MPI: one rank, never decomposed

Domain::Domain(Communicator, int, std::array<bool, 3>, std::array<double, 3>, std::array<double, 3>, double)
    : dimension_(0), wraps_{}, lo_{}, hi_{}, support_(0.0) {
  throw std::invalid_argument("Domain: this sphark is built without MPI");
}
int Domain::owner(double) const { return 0; }
void Domain::cut(std::vector<double>, const std::vector<double>&) {}
void Domain::recut_by_histogram(const ParticleView&, double) {}
LocalParticles Domain::decompose(const ParticleView& all) { return to_particles(all, dimension_); }
int Domain::exchange(const ParticleView&, const double*, std::size_t, std::span<const double>, int flag,
                     std::optional<RhsFailure>&, long long) {
  return flag;
}
int Domain::finish(int flag, std::optional<RhsFailure>&, StepLimits&) { return flag; }
std::vector<double> Domain::all_gather(std::span<const double> mine) const { return {mine.begin(), mine.end()}; }
std::optional<LocalParticles> Domain::migrate(const ParticleView&) { return std::nullopt; }
LocalParticles Domain::key_block(const ParticleView& own) const { return to_particles(own, dimension_); }
double Domain::imbalance(double) const { return 1.0; }

#endif

}  // namespace sphark::parallel
