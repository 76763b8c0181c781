#pragma once
// Internal to src/io: a check of the root group's attribute messages, made before libhdf5
// opens a file that may be corrupt (read_output, read_initial_particles).
//
// libhdf5 1.10 decodes every attribute message of an object header when any attribute of the
// object is looked up (H5Aexists, H5Aopen), and its decoder copies the attribute's data, sized
// from the message's datatype and dataspace, without checking that size against the message:
// a corrupt dataspace makes it read past its buffer (issue 15,
// tests/fuzz/findings/hdf5_attribute_overflow.fuzz) — bytes that are not the file's, or a
// crash. The check walks the root group's object header (versions 1 and 2, every continuation
// chunk) from the file's bytes and sizes each attribute message as the decoder will; a message
// whose parts run past it, or past the file, refuses the file. Attributes stored densely (in a
// fractal heap, what libhdf5 does for many attributes with the newest file format) and
// datatypes or dataspaces shared between objects are not in the header: not checked.
#include <optional>
#include <string>

namespace sphark::io::detail {

// The first unsound attribute message of the root group of the HDF5 file at `path`, as "the
// root group's attribute message at byte B ...", or nothing. Throws std::runtime_error when
// the file cannot be read.
std::optional<std::string> root_attribute_problem(const std::string& path);

}  // namespace sphark::io::detail
