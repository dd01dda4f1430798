// Output helpers: atomic file writes (temporary name, then rename), number formatting.
#pragma once

#include <cstddef>
#include <string>

namespace spm::studies {

/// 17 significant digits (round-trips every double), "" for a non-finite value.
std::string fmt17(double v);
/// Compact form for tables: %.*g.
std::string fmtg(double v, int digits = 6);

/// Writes `content` to `path` through `path.tmp.<pid>` and a rename, so that a reader never
/// sees a half-written file and an old file is replaced only by a complete new one.
/// Throws std::runtime_error naming the file on failure.
void write_file_atomic(const std::string& path, const std::string& content);

/// Creates `dir` (and parents) and checks that a file can be written in it. Throws
/// std::runtime_error naming the folder and the reason.
void prepare_output_dir(const std::string& dir);

std::string html_escape(const std::string& s);

/// "1 start", "2 starts": a count and its noun, plural when the count is not 1.
std::string plural(std::size_t n, const std::string& noun);

}  // namespace spm::studies
