// User initial conditions (docs/cases.md "Initial conditions from a file", "Expressions"): the
// parts of a Scene that say where the particles come from when not from constant regions.
// Plain data, no HDF5 or muparser type: scene.hpp holds them; src/initial_file.cpp and
// src/expressions.cpp act on them.
#pragma once

#include <array>
#include <cstdio>
#include <optional>
#include <string>

namespace sphark {

// [initial] file = "ics.h5": the gas particles are read from an HDF5 file (a sphark-1 output or
// the minimal layout) instead of being set up from [[regions]].
struct InitialFile {
  std::string path;   // as given; relative paths are relative to the working directory
  long snapshot = 0;  // sphark-1 files: which snapshot (negative: counted from the end)
  double h = 0.0;     // particles.h; 0 = from the file's case (sphark-1) or h_factor (V/n)^(1/D)
  std::string where;  // "case.toml:12: initial.file" for messages
};

// A region field given as a string: a muparser expression of x, y, z, r (= |x − centre|), t = 0.
struct FieldExpression {
  std::string text;
  std::string where;  // "case.toml:12: regions.0.pressure" for messages
};

// The fields of one [[regions]] table given as expressions (the others are numbers).
struct RegionExpressions {
  std::optional<FieldExpression> density, pressure;
  std::array<std::optional<FieldExpression>, 3> velocity;
  std::array<double, 3> centre{0.0, 0.0, 0.0};  // [[regions]] centre: the origin of r

  bool any() const { return density || pressure || velocity[0] || velocity[1] || velocity[2]; }
};

// A value found in the user's input, for a message: 6 significant digits ("0.7", "-1", "nan").
inline std::string user_value_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace sphark
