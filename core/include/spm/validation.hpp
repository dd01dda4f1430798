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

/// The value as a config would write it (up to 17 significant digits, no trailing zeros).
inline std::string field_value(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

/// Throws std::invalid_argument "invalid WHAT: field: message; ..." when `issues` is not empty.
inline void throw_if_invalid(const std::vector<FieldIssue>& issues, const std::string& what) {
  if (issues.empty()) return;
  std::string s = "invalid " + what + ": ";
  for (std::size_t k = 0; k < issues.size(); ++k) s += (k ? "; " : "") + issues[k].str();
  throw std::invalid_argument(s);
}

}  // namespace spm
