// Reading sampled orientations from CSV files: Euler angles (columns t_s, psi_rad, phi_rad,
// delta_rad) and unit quaternions (columns t_s, qw, qx, qy, qz); and, by the same reader, any
// table of named numeric columns (a reference front).
#pragma once

#include <array>
#include <istream>
#include <stdexcept>
#include <string>
#include <vector>

namespace spm::studies {

struct EulerSamples {
  std::vector<double> t;
  std::array<std::vector<double>, 3> x;  // psi, phi, delta
};

/// Sampled unit quaternions (qw, qx, qy, qz): Rp = R(q), platform to base.
struct QuaternionSamples {
  std::vector<double> t;
  std::array<std::vector<double>, 4> q;  // qw, qx, qy, qz, as read (not normalized)
};

/// A problem in a CSV file: `what()` reads "FILE:LINE: message", or "FILE: message" for a
/// problem with the file as a whole (line 0: it does not exist, cannot be opened).
class CsvError : public std::runtime_error {
 public:
  CsvError(const std::string& file, std::size_t line, const std::string& msg);
  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }  ///< 1-based; 0: the file as a whole
  /// "FILE:LINE", or "FILE" for line 0.
  std::string where() const;
  const std::string& message() const { return msg_; }  ///< without "FILE:LINE: "

 private:
  std::string file_, msg_;
  std::size_t line_;
};

/// Header row required, in any column order, extra columns ignored; '#' lines, blank lines and a
/// UTF-8 byte-order mark skipped. Every value finite, t strictly increasing, at least 2 rows.
/// A file that does not exist: the message says so, with the most similar file name in its
/// folder when one is close ("did you mean tilt_s.csv?").
EulerSamples read_euler_csv(const std::string& path);
/// The same over a stream; `path` names it in the errors.
EulerSamples read_euler_csv(std::istream& in, const std::string& path);

/// The same format with columns t_s, qw, qx, qy, qz; at least 3 rows, and every row a unit
/// quaternion (to QuaternionTrajectory::kNormTol) within QuaternionTrajectory::kMaxStepRad of
/// rotation of the previous one: whatever QuaternionTrajectory refuses is a CsvError at its line.
QuaternionSamples read_quaternion_csv(const std::string& path);
QuaternionSamples read_quaternion_csv(std::istream& in, const std::string& path);

/// Named numeric columns of a CSV file.
struct CsvColumns {
  std::vector<std::vector<double>> cols;  ///< one per name, in the order of the names asked
  std::vector<std::size_t> lines;         ///< each row's line number
  std::vector<std::string> comments;      ///< each '#' line's text after the '#', trimmed
};

/// The columns `names` of a CSV file, read as the trajectory files are (header row in any
/// column order, extra columns ignored, '#' lines, blank lines and a byte-order mark skipped,
/// cells trimmed, every value of a named column finite, the same size limits), no column being
/// a time; at least `min_rows` rows. Throws CsvError.
CsvColumns read_csv_columns(const std::string& path, const std::vector<std::string>& names,
                            std::size_t min_rows = 1);

/// A plausibility check of a file's times t_s (strictly increasing): a message when they look
/// like milliseconds (median step >= 1 and span > 100, or every time an integer and the span
/// > 60), else "". A warning, never an error: a slow motion sampled every second is legal.
std::string milliseconds_warning(const std::vector<double>& t);

}  // namespace spm::studies
