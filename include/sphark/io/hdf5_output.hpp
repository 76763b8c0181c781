// HDF5 output of particle snapshots and per-step diagnostics, with an XDMF
// companion file so that ParaView can open the run directly, and a reader.
//
// File layout ("sphark-1"):
//   /                      attributes: format = "sphark-1" (string), dimension (int),
//                                      gamma (double), case (string: the case TOML text)
//   /snapshots/000000 ...  one group per snapshot, 6-digit zero-padded, in write order;
//                          attributes time (double), step (int64); datasets
//                          position, velocity (n x D double), density, internal_energy,
//                          pressure, mass (n double), id (n int64); with the modern scheme
//                          also smoothing_length (adaptive h) and alpha (the viscosity
//                          switch's α, part of the state). n may differ between snapshots and
//                          may be 0.
//   /snapshots/NNNNNN/boundary  (walls, flow boundaries, periodic axes) what a restart needs
//                          beyond the gas: BoundarySnapshot below, docs/output.md.
//   /diagnostics           1-D extendible chunked series, one entry per appended row:
//                          time, dt, mass, energy (double), step, rhs_evals (int64),
//                          momentum (k x D double).
//   /xdmf                  helper datasets referenced only by the .xmf file (see
//                          src/io/xdmf.cpp); not part of the particle data.
// The XDMF file sits next to the .h5 (xdmf_path_for) and refers to it by basename.
//
// Durability: write_snapshot() ends with a global H5Fflush, so a process killed at any
// later point (even by SIGKILL) leaves a file that opens with every snapshot written so
// far and every diagnostics row appended before that snapshot. The disk space a snapshot
// needs is reserved before HDF5 writes any of it; when it cannot be (full disk, size limit)
// write_snapshot throws having written nothing, and the file keeps the snapshots before.
//
// Creation (docs/output.md "How the files are created"): the writer takes an exclusive lock
// (PATH.lock, flock) for its lifetime and writes PATH.tmp; the first complete snapshot (or
// flush(), or close()) renames it to PATH and writes the .xmf. Until then an existing PATH
// and .xmf are untouched; a writer destroyed by an exception before that removes PATH.tmp.
//
// This header deliberately keeps the HDF5 C API (and its types) out: see the pimpl.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "sphark/parallel/communicator.hpp"

namespace sphark::io {

// Value of the root attribute `format`.
inline constexpr const char* output_format_name = "sphark-1";

// The group `boundary` of a snapshot (docs/output.md "The boundary group"): the state of a
// scene with walls, flow boundaries or a periodic axis beyond the gas datasets, for a restart.
struct BoundarySnapshot {
  // The state's particles that are not gas (inflow zone, outflow buffer), m of them, with
  // their place in the state's particle order (the gas of the snapshot fills the others).
  std::vector<std::int64_t> index;                     // m
  std::vector<double> position, velocity;              // m*D, not wrapped
  std::vector<double> density, internal_energy, mass;  // m
  std::vector<std::int64_t> id;                        // m
  std::vector<std::int32_t> kind;                      // m: 1 inflow, 2 buffer
  std::vector<std::int32_t> owner;                     // m: 2·axis + side of its boundary
  // The Morris wall particles, w of them: their ids and their evolving density and energy.
  std::vector<std::int64_t> wall_id;
  std::vector<double> wall_density, wall_internal_energy;
  // Gas particles whose position in the state is not the snapshot's wrapped one: their index
  // in the snapshot's datasets and the position (u, u*D).
  std::vector<std::int64_t> unwrapped_index;
  std::vector<double> unwrapped_position;
  std::int64_t next_id = 0;  // the id the next new particle gets
  // Each boundary side with behaviour: group sides/NAME (x_min, …), attributes kind (string),
  // axis, side (int) and what its save hook wrote (double each).
  struct Side {
    std::string name, kind;
    int axis = 0, side = 0;
    std::vector<std::pair<std::string, double>> values;
  };
  std::vector<Side> sides;
};

// One snapshot to write. The spans are only read during write_snapshot().
struct SnapshotData {
  int dimension = 0;  // must equal the writer's dimension
  double time = 0.0;
  std::int64_t step = 0;
  std::size_t n = 0;  // number of particles
  std::span<const double> position, velocity;  // n*D, particle-major: x0 y0 x1 y1 ...
  std::span<const double> density, internal_energy, pressure, mass;  // n
  std::span<const std::int64_t> id;                                   // n
  // Written when not empty (n each): the modern scheme's per-particle h and switch α.
  std::span<const double> smoothing_length, alpha;
  const BoundarySnapshot* boundary = nullptr;  // written as the group `boundary` when given
};

// One row of the per-step diagnostics; only the first D momentum components are stored.
struct DiagnosticsRow {
  double time = 0.0, dt = 0.0;
  std::int64_t step = 0, rhs_evals = 0;
  double mass = 0.0;
  std::array<double, 3> momentum{};
  double energy = 0.0;
};

class SnapshotWriter {
 public:
  // Checks `path` and xdmf_path_for(path), locks the output and creates `path`.tmp (renamed
  // to `path` at the first snapshot, when the .xmf is written too). Throws
  // std::runtime_error naming the path and the reason if either file exists and `overwrite`
  // is false, is a directory or not a regular file, if its directory is missing or not
  // writable, if another writer holds the output's lock, or if it cannot be created;
  // std::invalid_argument if `path` is empty or ends in .xmf, or `dimension` is not 1, 2 or 3.
  //
  // On a communicator of several ranks every rank constructs the writer of the one file and
  // every call below is collective, close() and the destructor too (destroy it on every rank
  // together, or after a failure that every rank shares: parallel::on_every_rank): parallel HDF5 writes, in each dataset, every rank's rows
  // concatenated in rank order (SnapshotData and BoundarySnapshot hold this rank's rows; time,
  // step, next_id and the sides must be the same on every rank); the diagnostics rows are rank
  // 0's. Rank 0 alone checks the paths, holds the lock, reserves the space, renames and writes
  // the .xmf; a failure on any rank throws on every rank.
  SnapshotWriter(const std::string& path, int dimension, double gamma, const std::string& case_text, bool overwrite,
                 const parallel::Communicator& comm = parallel::Communicator());
  // Closes (and flushes) like close(); never throws (reports failures on stderr). Destroyed
  // by an exception before the first snapshot, it removes the temporary instead: an existing
  // output stays as it was.
  ~SnapshotWriter();
  SnapshotWriter(const SnapshotWriter&) = delete;
  SnapshotWriter& operator=(const SnapshotWriter&) = delete;
  SnapshotWriter(SnapshotWriter&&) noexcept;
  SnapshotWriter& operator=(SnapshotWriter&&) noexcept;  // closes the current file first

  // Writes group /snapshots/NNNNNN, then the diagnostics rows buffered so far, flushes
  // the file to disk and rewrites the XDMF file (atomically, via rename).
  // Throws std::invalid_argument (and writes nothing) if the data is inconsistent
  // (dimension mismatch, a span of the wrong length); std::runtime_error on I/O failure;
  // std::logic_error after close().
  void write_snapshot(const SnapshotData& snapshot);

  // Buffers a row in memory; it is written at the next snapshot, flush() or close().
  void append_diagnostics(const DiagnosticsRow& row);

  // Writes the buffered diagnostics rows and flushes the file to disk (and renames it into
  // place if no snapshot did yet). No-op after close().
  void flush();

  // Writes the buffered rows, closes the file (renaming it into place if no snapshot did
  // yet) and releases the lock. Idempotent.
  void close();

  // Before the first snapshot: closes without putting the file in place — an existing output
  // stays as it was, the temporary is removed, the lock released (a run stopped before it
  // wrote anything: run.hpp RunOptions::interrupt). After it, close(). Collective like close().
  void abandon();

  bool is_open() const;
  std::size_t snapshot_count() const;
  int dimension() const;
  const std::string& path() const;
  const std::string& xdmf_path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct Snapshot {
  double time = 0.0;
  std::int64_t step = 0;
  std::vector<double> position, velocity;  // n*D, particle-major
  std::vector<double> density, internal_energy, pressure, mass;
  std::vector<std::int64_t> id;
  std::vector<double> smoothing_length, alpha;  // empty if the snapshot has none
  std::optional<BoundarySnapshot> boundary;  // if the snapshot has the group
  std::size_t size() const { return density.size(); }
};

struct Diagnostics {
  std::vector<double> time, dt, mass, energy;
  std::vector<std::int64_t> step, rhs_evals;
  std::vector<double> momentum;  // k*D, row-major
  std::size_t size() const { return time.size(); }
};

struct OutputFile {
  std::string format;
  int dimension = 0;
  double gamma = 0.0;
  std::string case_text;
  std::vector<Snapshot> snapshots;  // in write order
  Diagnostics diagnostics;
};

// Reads a whole output file. Throws std::runtime_error naming the file and the problem
// (missing file, not an HDF5 file, wrong `format` attribute, missing or misshapen
// dataset or attribute).
OutputFile read_output(const std::string& path);

// foo/bar.h5 -> foo/bar.xmf (the extension of the last path component is replaced or added).
std::string xdmf_path_for(const std::string& h5_path);

}  // namespace sphark::io
