#pragma once
// Internal to src/io: a check of the object headers of a file (their attribute messages, a
// dataset's layout against its elements), made before libhdf5 opens a file that may be corrupt
// (read_output, read_initial_particles).
//
// libhdf5 1.10 decodes every attribute message of an object header when any attribute of the
// object is looked up (H5Aexists, H5Aopen), and its decoder copies the attribute's data, sized
// from the message's datatype and dataspace, without checking that size against the message:
// a corrupt dataspace makes it read past its buffer (issue 15,
// tests/fuzz/findings/hdf5_attribute_overflow.fuzz) — bytes that are not the file's, or a
// crash; a message of a version it does not know makes its clean-up crash
// (hdf5_attribute_release_crash.fuzz). The check walks every object header reachable from the
// root group (groups of the symbol-table kind, libhdf5's default: their B-tree, symbol nodes and
// local heap; groups of the newest format: their link messages), versions 1 and 2 with every
// continuation chunk, from the file's bytes, and sizes each attribute message as the decoder
// will; a message whose parts run past it, or past the file, refuses the file. A dataset's
// compact or contiguous data must hold what its dataspace and datatype say (libhdf5 copies that
// many bytes: tests/fuzz/findings/hdf5_dataset_read_overflow.fuzz). Not checked:
// attributes and links stored densely (in a fractal heap, what libhdf5 does for many of them
// with the newest file format), datatypes or dataspaces shared between objects.
#include <optional>
#include <string>

namespace sphark::io::detail {

// The first unsound object header, attribute message or dataset layout of the HDF5 file at
// `path`, as "the object header of '/a/b' (at byte B) ...", or nothing. Throws std::runtime_error when the
// file cannot be read.
std::optional<std::string> object_header_problem(const std::string& path);

}  // namespace sphark::io::detail
