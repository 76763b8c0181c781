// Domain decomposition (issue 13, step 2; internal to the library): which rank owns which
// particles, the halo copies the Rhs needs from the other ranks, the migration of particles
// between steps, and the snapshot's key blocks (one per rank).
//
// Ownership: slabs along one axis (the domain's longest), rank q owning the particles whose
// coordinate x_a (wrapped on a periodic axis) lies in [cut_q, cut_q+1). The cuts balance the
// particle count at the start; every 10 steps the ranks compare their measured Rhs work, and
// when one's is more than 10% above the mean at two looks in a row the cuts move to the
// quantiles of the particles weighted by their rank's work per particle (the particles cross
// fixed cuts as they move, and a shocked region costs twice as much per particle), from a
// histogram of the axis summed over the ranks (O(bins) per rank, not O(particles)).
//
// Bitwise the serial run. The serial Rhs visits the cells of one grid — spanning the bounding
// box of all particles — in a fixed order, particles within a cell in the order of their state
// index, and adds every contribution to a particle in that order (src/hydro/pair_traversal.hpp).
// Each rank here evaluates the Rhs on its own particles merged with halo copies of every other
// rank's particle in a cell next to (or in) a cell holding one of its own, ordered by key (the
// serial state index; a flow boundary's new and removed particles renumber it, as the serial
// run's state does), on the grid of the whole problem (the global bounding box and count:
// CellList::set_extent). A particle it
// owns then sees the same neighbours in the same cells in the same order, and its sums are the
// serial ones bit for bit; the step limits of owned particles only (a halo copy's sums lack its
// own neighbours) are reduced with a global minimum. The state stays in key order on every rank.
//
// Every function here is collective: every rank of the communicator calls it, in the same order.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sphark/integrate/ode_system.hpp"
#include "sphark/neighbours/cell_list.hpp"
#include "sphark/parallel/communicator.hpp"
#include "sphark/timestep.hpp"

namespace sphark::parallel {

// The particles of one rank as the decomposition moves them: D positions and velocities per
// particle, density, energy, mass, key, id and tag, in key order. The key is the particle's
// index in the serial run's state (the order of its sums: the decomposition keeps it, the
// system renumbers it when particles are created or removed); the id is its name; the tag is
// the system's label (its kind and owning boundary), carried along. Halo copies (exchange)
// carry the key only: id and tag are empty.
struct LocalParticles {
  std::vector<double> position, velocity, density, energy, mass;
  std::vector<std::int64_t> key, id;
  std::vector<std::int32_t> tag;
  std::size_t size() const { return key.size(); }
};

// A rank's particles where they are (the state's arrays, the system's masses, keys, ids and
// tags; tag null: all 0): the same fields, read in place — the Rhs copies nothing to exchange
// its halo.
struct ParticleView {
  const double *position = nullptr, *velocity = nullptr, *density = nullptr, *energy = nullptr, *mass = nullptr;
  const std::int64_t *key = nullptr, *id = nullptr;
  const std::int32_t* tag = nullptr;
  std::size_t n = 0;
  static ParticleView of(const LocalParticles& p);
};
LocalParticles to_particles(const ParticleView& v, int dimension);

// What the halo exchange of the last Rhs moved (`sphark run -v`), summed over evaluations.
struct ExchangeStats {
  long long evaluations = 0;
  long long halo_particles = 0;  // copies received by this rank
  long long bytes_sent = 0;
  long long migrations = 0, migrated_particles = 0, rebalances = 0;
  double seconds = 0.0;       // in the exchange, the Morris walls' fields and the migration (packing, MPI with its waits, merging)
  double work_seconds = 0.0;  // the Rhs's own work on this rank (the pair loop and around it)
};

class Domain {
 public:
  // The decomposition of a scene's gas over `comm`'s ranks: dimension D, the axes the search
  // wraps across, the domain box and the kernel support (the cell size of the Rhs's grid).
  Domain(Communicator comm, int dimension, std::array<bool, 3> wraps, std::array<double, 3> domain_min,
         std::array<double, 3> domain_max, double support);

  const Communicator& communicator() const { return comm_; }
  int axis() const { return axis_; }

  // The initial cut of `all` — every particle, the same on every rank (the set-up is made on
  // each), in key order —: the particles this rank keeps, in key order.
  LocalParticles decompose(const ParticleView& all);

  // The Rhs's halo on this rank: copies of the other ranks' particles that its own `own` need
  // (in key order), and the grid extent of all ranks' particles and of the n_fixed read-only
  // particles every rank holds (walls: positions `fixed`, D per particle).
  struct Combined {
    LocalParticles copies;
    std::array<double, 3> extent_lo{}, extent_hi{};
    std::size_t extent_n = 0;
  };
  // The Rhs's start, in one collective and the exchange. First the agreement on a refused
  // state: `flag` is this rank's check (0, > 0 recoverable, < 0 not) and `failure` its reason;
  // the same flag is returned on every rank (unrecoverable if any rank's is, else recoverable if
  // any is, else 0), and `failure` becomes, on every rank, that of the failing rank whose
  // particle comes first — by `order`, its place in the serial run's check, or (−1) by its id —
  // so that ranks whose particles are all fine learn why. On a refusal nothing is exchanged;
  // else the halo (combined()). `reach`: coordinates
  // along axis() of other points whose neighbourhoods this rank reads (its Morris walls and
  // their mirror points): the halo covers their cells as it covers its own particles'.
  int exchange(const ParticleView& own, const double* fixed, std::size_t n_fixed, std::span<const double> reach,
               int flag, std::optional<RhsFailure>& failure, long long order = -1);
  const Combined& combined() const { return combined_; }
  // The Rhs's end, in one collective: the agreement on each rank's flag (as exchange's; the
  // first failing rank's reason) and, when none failed, `limits` become their global minima.
  int finish(int flag, std::optional<RhsFailure>& failure, StepLimits& limits);

  // The rank that owns a point of coordinate x along axis() (wrapped on a periodic axis).
  int owner(double x) const;

  // Every rank's `mine`, concatenated in rank order, on every rank (one collective when every
  // rank's is empty, two otherwise).
  std::vector<double> all_gather(std::span<const double> mine) const;

  // Between steps: when some particle is a kernel support past its rank's slab (or the counts
  // are out of balance: the cuts move first), every particle to the rank that owns its position
  // now. The new particles of this rank, or nothing when none moved (the same answer on every
  // rank).
  std::optional<LocalParticles> migrate(const ParticleView& own);

  // For a snapshot, written collectively (io::SnapshotWriter): the particles of every rank
  // whose keys are in this rank's block, in key order. The K keys (0 … K−1, the serial run's
  // order) are cut into P blocks [⌊K r/P⌋, ⌊K (r+1)/P⌋): block r is rank r's, so each rank
  // writes consecutive rows of the file and holds about K/P particles (not all K on one rank).
  LocalParticles key_block(const ParticleView& own) const;

  const ExchangeStats& stats() const { return stats_; }
  // The Rhs's own work on this rank (seconds, waits excluded): what the cuts balance.
  void add_work(double seconds) {
    work_since_recut_ += seconds;
    stats_.work_seconds += seconds;
  }
  // Time the Rhs spent in other communication (the Morris walls' fields), for `sphark run -v`.
  void add_communication(double seconds) { stats_.seconds += seconds; }
  // A per-rank quantity's largest over its mean (`sphark run -v`: particles, work).
  double imbalance(double local) const;

 private:
  void cut(std::vector<double> coordinates, const std::vector<double>& weights);
  void recut_by_histogram(const ParticleView& own, double weight);
  template <class Weight, class At>
  void place_cuts(std::size_t n, Weight w, At at);
  template <int D>
  CellList<D>& grid();
  template <int D>
  void local_range(const ParticleView& own, std::span<const double> reach, const double* box, double range[2]);
  template <int D>
  void halo_ranges(const ParticleView& own, const std::vector<double>& starts, std::size_t stride,
                   std::vector<std::vector<double>>& send);
  // The agreed flag of every rank's (flag, order, id) at all[q * stride + first …], with the
  // failure of the lowest-ordered failing rank broadcast to every rank.
  int agreed(const std::vector<double>& all, std::size_t stride, std::optional<RhsFailure>& failure) const;

  Communicator comm_;
  int dimension_, axis_ = 0;
  std::array<bool, 3> wraps_;
  std::array<double, 3> lo_, hi_;
  double support_;
  std::vector<double> cuts_;  // size + 1 bounds along axis_
  CellList<1> grid1_;
  CellList<2> grid2_;
  CellList<3> grid3_;
  Combined combined_;
  std::vector<std::vector<double>> send_;  // the halo copies for each rank (kept: no allocation per Rhs)
  ExchangeStats stats_;
  int calls_since_recut_ = 0, looks_out_of_balance_ = 0;
  double work_since_recut_ = 0.0;
};

}  // namespace sphark::parallel
