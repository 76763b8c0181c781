// Case files: a TOML description of one run, read and validated into a Scene (scene.hpp).
// The TOML library stays inside src/config.cpp; nothing here depends on it.
//
// Every problem with a case is reported as a CaseError whose message names the place, the key,
// the value and what is allowed, e.g.
//   riemann.toml:12: integrator.courant = 2.5: must be in (0, 2)
//   riemann.toml:7: particles.cuont = 200: unknown key; did you mean 'particles.count'? ...
// Values that came from an override are located as "riemann.toml (override)".
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "sphark/scene.hpp"

namespace sphark {

// Parse and validate a case given as TOML text.
//
// source_name: the file the text came from; used in messages, and its stem ("riemann" for
//   "cases/riemann.toml") becomes scene.name (and so the default output file "riemann.h5").
// overrides: "KEY=VALUE" strings applied, in order, to the parsed TOML before validation.
//   KEY is a dotted path: "particles.count", "integrator.method", "regions.0.density" (first
//   [[regions]] table), "domain.max.1" (second component of domain.max). VALUE is a TOML value
//   ("200", "\"arkode\"", "[0.1, 0.3]"); a VALUE that is not valid TOML is taken as a string, so
//   "integrator.method=arkode" works. An override of a key the schema does not know is an error.
//
// Absent keys keep Scene's defaults, except output.file (<scene.name>.h5) and integrator.table,
// which is never left empty: "midpoint" for mode = "fixed", "ARKODE_HEUN_EULER_2_1_2" for
// "adaptive"; a given table name is stored in its canonical SUNDIALS spelling.
// scene.case_text holds the TOML after the overrides, re-serialised; parsing it again (with the
// same source_name) gives the same Scene. Throws CaseError.
Scene parse_scene(std::string_view toml_text, std::string_view source_name,
                  const std::vector<std::string>& overrides = {});

// Read the case file at `path` (CaseError if it cannot be read) and parse it as above;
// scene.name is the file stem.
Scene load_scene(const std::string& path, const std::vector<std::string>& overrides = {});

}  // namespace sphark
