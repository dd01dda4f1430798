// Reading sampled Euler angles from a CSV file (columns t_s, psi_rad, phi_rad, delta_rad).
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

/// A problem in a CSV file: `what()` reads "FILE:LINE: message".
class CsvError : public std::runtime_error {
 public:
  CsvError(const std::string& file, std::size_t line, const std::string& msg);
  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  const std::string& message() const { return msg_; }  ///< without "FILE:LINE: "

 private:
  std::string file_, msg_;
  std::size_t line_;
};

/// Header row required, in any column order, extra columns ignored; '#' lines and blank lines
/// skipped. Every value finite, t strictly increasing, at least 2 rows.
EulerSamples read_euler_csv(const std::string& path);
/// The same over a stream; `path` names it in the errors.
EulerSamples read_euler_csv(std::istream& in, const std::string& path);

}  // namespace spm::studies
