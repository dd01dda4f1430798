// Output helpers: atomic file writes (temporary name, then rename), the output folder, and the
// numbers and counts of every output file and terminal line.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>

#include "spm/validation.hpp"

namespace spm::studies {

// The studies' number formats are one family, spm::format_number (%.*g in the C locale):
// fmt17 for files (it round-trips), fmtg for tables and terminal lines.

/// 17 significant digits (round-trips every double), "" for a non-finite value.
inline std::string fmt17(double v) { return std::isfinite(v) ? format_number(v, 17) : ""; }
/// Compact form for tables: `digits` significant digits.
inline std::string fmtg(double v, int digits = 6) { return format_number(v, digits); }

/// Writes `content` to `path` through `path.tmp.<pid>` and a rename, so that a reader never
/// sees a half-written file and an old file is replaced only by a complete new one.
/// Throws std::runtime_error naming the file on failure.
void write_file_atomic(const std::string& path, const std::string& content);

/// Creates `dir` (and parents) and checks that a file can be written in it. Throws
/// std::runtime_error naming the folder and the reason.
void prepare_output_dir(const std::string& dir);

/// "1 start", "2 starts": a count and its noun, plural when the count is not 1.
std::string plural(std::size_t n, const std::string& noun);

}  // namespace spm::studies
