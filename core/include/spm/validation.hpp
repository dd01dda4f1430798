// What an options struct's validate() returns: every problem, each naming its field (as Ceres'
// Solver::Options::IsValid), so that a caller can map the field to its own names (a config's
// JSON pointer) instead of restating the rule. Entry points call validate() themselves.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace spm {

struct FieldIssue {
  std::string field;    ///< the struct's member, e.g. "serial_tol"
  std::string message;  ///< what is wrong, starting with the value, e.g. "2 is out of range: ..."
  std::string str() const { return field + ": " + message; }
};

/// A number in a message as a config would write it: up to `precision` significant digits (17
/// round-trips every double), no trailing zeros.
inline std::string format_number(double v, int precision = 17) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

/// Throws std::invalid_argument "invalid WHAT: message; message ..." when `errors` is not empty.
inline void throw_if_invalid(const std::vector<std::string>& errors, const std::string& what) {
  if (errors.empty()) return;
  std::string s = "invalid " + what + ": ";
  for (std::size_t k = 0; k < errors.size(); ++k) s += (k ? "; " : "") + errors[k];
  throw std::invalid_argument(s);
}

/// The same for field issues: "invalid WHAT: field: message; ...".
inline void throw_if_invalid(const std::vector<FieldIssue>& issues, const std::string& what) {
  if (issues.empty()) return;
  std::vector<std::string> errors;
  for (const FieldIssue& i : issues) errors.push_back(i.str());
  throw_if_invalid(errors, what);
}

}  // namespace spm
