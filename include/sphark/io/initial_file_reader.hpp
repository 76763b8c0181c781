// Reading an initial-condition file ([initial] file, docs/cases.md "Initial conditions from a
// file"): the particles as stored, checked for presence, shape and type only; the values are
// checked against the case by make_file_initial_conditions (initial_file.hpp).
//
// Two layouts:
//   sphark-1 (an output of `sphark run`, output.md): snapshot K of /snapshots (K < 0 counts
//     from the end), its datasets position, velocity, density, internal_energy, pressure, mass,
//     id; the root attributes dimension and case;
//   minimal: root datasets position (n×D), velocity (n×D), mass (n), floating-point; density
//     (n) and pressure or internal_energy (n), optional as the set-up says; id (n, integer),
//     optional.
// A file with a root attribute `format` is read as sphark-1, any other as minimal.
#pragma once

#include <string>

#include "sphark/io/hdf5_output.hpp"

namespace sphark::io {

struct InitialParticles {
  bool sphark_format = false;  // sphark-1 (else the minimal layout)
  std::string group;           // where the datasets are: "/snapshots/000000/" or "/"
  std::string case_text;       // sphark-1: the root attribute `case`
  Snapshot data;               // time and step are not used; absent datasets are empty
  bool has_density = false, has_internal_energy = false, has_pressure = false, has_id = false;
  std::size_t size() const { return data.mass.size(); }
};

// Throws CaseError whose message starts with `where` (the case's "FILE:LINE: initial.file = ...")
// and names the dataset: missing, not floating-point (integer for id), wrong shape, a
// dimension other than `dimension`; or the file is missing or not HDF5.
InitialParticles read_initial_particles(const std::string& path, long snapshot, int dimension, const std::string& where);

}  // namespace sphark::io
