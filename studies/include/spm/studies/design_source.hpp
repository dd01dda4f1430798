// A design taken from a file instead of the config's design block (README "Picking a design"):
// `--design result.json` (an optimize study's best design), `--design front.json:17` or
// `--design front.csv:17` (row 17 of a Pareto front, 0-based, the report's "front design #17"),
// or any JSON file holding a design block (top level, or under "design").
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "spm/studies/config.hpp"

namespace spm::studies {

/// The design block `source` names, as JSON. `like`: a design block whose value types the
/// columns of a CSV row are read as (numbers, vectors "a b c", matrices "a b c; d e f; ...",
/// strings; "payload.mass_kg" for payload's mass_kg). Throws ConfigError (file: the source)
/// naming what is wrong: no such file, no row 17, no design in it.
nlohmann::json design_from_source(const std::string& source, const nlohmann::json& like);

/// load_config(path) with its design block replaced by `design_source`'s (when not empty): the
/// whole config validated again, the design's problems reported against the source.
StudyConfig load_config_with_design(const std::string& path, const std::string& design_source);

}  // namespace spm::studies
