// Private to src/io: the XDMF companion file of an HDF5 output file, and the names of
// the HDF5 objects that both the writer (hdf5_output.cpp) and the XDMF text refer to.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace sphark::io::detail {

// "000042": the name of snapshot `index` inside /snapshots (at least 6 digits).
std::string snapshot_name(std::size_t index);
// "/snapshots/000042"
std::string snapshot_group_path(std::size_t index);

// Helper datasets under /xdmf that exist only for the XDMF readers:
//   /xdmf/connectivity_<n>   int64 0..n-1, one per distinct particle count n
//   /xdmf/position_xyz/NNNNNN  n x 3 positions padded with y = z = 0, 1-D runs only
inline constexpr const char* xdmf_group_path = "/xdmf";
inline constexpr const char* xdmf_padded_position_group_path = "/xdmf/position_xyz";
std::string connectivity_dataset_path(std::size_t n);
std::string padded_position_dataset_path(std::size_t index);

// What the XDMF file needs to know about one written snapshot.
struct XdmfGrid {
  std::size_t index = 0;  // snapshot index (group /snapshots/<snapshot_name(index)>)
  double time = 0.0;
  std::int64_t step = 0;
  std::size_t n = 0;
};

// The text of one <Grid> of the temporal collection. `h5_basename` is the file name of
// the .h5 without directories (the .xmf lives in the same directory).
std::string render_xdmf_grid(const std::string& h5_basename, int dimension, const XdmfGrid& grid);

// The whole document around the already rendered grids (concatenated render_xdmf_grid).
std::string render_xdmf_document(const std::string& rendered_grids);

// Writes `text` to `path` (created or truncated); a partly written file is removed.
// Throws std::runtime_error.
void write_text_file(const std::string& path, const std::string& text);

// Writes `text` to `path` by writing `path`.tmp and renaming it over `path`, so that a
// reader (or a crash) never sees a partly written file. Throws std::runtime_error.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace sphark::io::detail
