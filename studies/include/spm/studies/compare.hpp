// `spmopt compare CONFIG A B ...`: designs side by side on the config's trajectory (and
// workspace): one report (metrics, torques, condition number, clearance), compare.json and
// compare.csv. A, B, ... are design sources (design_source.hpp), or "config" for the config's
// own design block.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "spm/studies/config.hpp"

namespace spm::studies {

/// Evaluates each design and writes DIR/report.html, compare.json and compare.csv (each
/// atomically); returns 0, or 2 when a source is refused (ConfigError thrown before anything
/// is written).
int run_compare(const StudyConfig& cfg, const std::vector<std::string>& sources,
                const std::string& out_dir, int threads, bool quiet, std::ostream& log);

}  // namespace spm::studies
