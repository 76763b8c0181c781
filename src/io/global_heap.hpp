#pragma once
// Internal to src/io: a check of an HDF5 file's global heap collections, made before a
// variable-length string is read from it (hdf5_output.cpp, read_string_attribute).
//
// libhdf5 1.10 parses a whole collection when it first reads an object of it, walking its
// entries by their stored sizes; an empty free-space entry (index 0, size 0) does not advance
// the walk and the read never returns, an entry larger than what is left of its collection
// makes it read past the collection (issue 15, tests/fuzz/findings/README.md). The check walks
// every collection the library could load the same way, from the file's bytes, and reports
// the first such entry. It does not need to know which collection an attribute uses: HDF5
// loads a collection only where the file holds its signature ("GCOL", version 1), so every
// place that does is checked (a chance match inside the data is skipped when its stated size
// runs past the end of the file, where HDF5 would refuse to read it too).
#include <optional>
#include <string>

namespace sphark::io::detail {

// The first unsound collection of the HDF5 file at `path`, as "the global heap collection at
// byte B has ...", or nothing when every collection walks to its end. Throws
// std::runtime_error when the file cannot be read.
std::optional<std::string> global_heap_problem(const std::string& path);

}  // namespace sphark::io::detail
