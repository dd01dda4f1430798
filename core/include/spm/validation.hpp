// What an options struct's validate() returns: every problem, each naming its field (as Ceres'
// Solver::Options::IsValid), so that a caller can map the field to its own names (a config's
// JSON pointer) instead of restating the rule. Entry points call validate() themselves.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace spm {

/// A number as a config would write it: the fewest significant digits, from 15, that read back
/// as `v` (so 0.015, not 0.014999999999999999), no trailing zeros. With `precision`: exactly
/// that many significant digits at most (std::ostream's default notation).
/// Appends `v` with `precision` significant digits (printf's %.*g in the C locale, by
/// std::to_chars: no stream, no locale, no allocation beyond `out`'s). `v` must be finite.
inline void append_number(std::string& out, double v, int precision) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision);
  if (r.ec == std::errc()) {
    out.append(buf, r.ptr);
    return;
  }
  std::ostringstream os;  // not reached for a finite double and a precision up to 40
  os.precision(precision);
  os << v;
  out += os.str();
}

inline std::string format_number(double v, int precision = 0) {
  if (!std::isfinite(v)) {  // "inf", "-inf", "nan" as std::ostream writes them
    std::ostringstream os;
    os << v;
    return os.str();
  }
  std::string s;
  if (precision > 0) {
    append_number(s, v, precision);
    return s;
  }
  for (int p = 15;; ++p) {
    s.clear();
    append_number(s, v, p);
    if (p >= 17 || std::strtod(s.c_str(), nullptr) == v) return s;
  }
}

/// The range a number must lie in: lo and hi, each end open or closed; an infinite end bounds
/// nothing. Every value must also be finite.
struct ValueRange {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool open_lo = false, open_hi = false;
  /// How the struct's documentation writes it, e.g. "(0, pi/2)"; null: the numbers.
  const char* text = nullptr;

  bool contains(double x) const {
    return std::isfinite(x) && (open_lo ? x > lo : x >= lo) && (open_hi ? x < hi : x <= hi);
  }
  /// The range in a unit that is `scale` struct units (degrees for radians: pi/180).
  ValueRange in_unit(double scale) const {
    return {lo / scale, hi / scale, open_lo, open_hi, nullptr};
  }
  /// "(0, 90)", "[0, 1]", "> 0", "<= 5".
  std::string str() const {
    if (text) return text;
    constexpr double inf = std::numeric_limits<double>::infinity();
    if (hi == inf) return (open_lo ? "> " : ">= ") + format_number(lo);
    if (lo == -inf) return (open_hi ? "< " : "<= ") + format_number(hi);
    return (open_lo ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
           (open_hi ? ")" : "]");
  }
};

/// "VALUE is out of range: expected a finite number RANGE UNIT": how every range issue reads,
/// the library's and a config's (which writes the value as given and the range in its units).
inline std::string out_of_range_message(const std::string& value, const ValueRange& range,
                                        const std::string& unit = "") {
  return value + " is out of range: expected a finite number " + range.str() +
         (unit.empty() ? "" : " ") + unit;
}

struct FieldIssue {
  std::string field;    ///< the struct's member, e.g. "serial_tol", "mode[1]"
  std::string message;  ///< what is wrong, starting with the value, e.g. "2 is out of range: ..."
  /// When the value left a range: that range, in the struct's units (a caller in other units
  /// states it in its own).
  std::optional<ValueRange> range = std::nullopt;
  std::string str() const { return field + ": " + message; }
};

/// Appends "V is out of range: expected an integer in [lo, hi]" (or ">= lo" when hi is the
/// type's largest) for `field` to `issues` when v lies outside [lo, hi]: how every struct's
/// validate() words an integer's range.
inline void check_integer(std::vector<FieldIssue>& issues, const std::string& field, long long v,
                          long long lo, long long hi = std::numeric_limits<long long>::max()) {
  if (v >= lo && v <= hi) return;
  issues.push_back(
      {field, std::to_string(v) + " is out of range: expected an integer " +
                  (hi == std::numeric_limits<long long>::max()
                       ? ">= " + std::to_string(lo)
                       : "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]")});
}

/// The issues of `issues` with field `field`.
inline std::vector<FieldIssue> issues_of(const std::vector<FieldIssue>& issues,
                                         const std::string& field) {
  std::vector<FieldIssue> out;
  for (const FieldIssue& i : issues)
    if (i.field == field) out.push_back(i);
  return out;
}

/// A message names other fields of its struct by their member names; `names` (member, the
/// caller's name) renames every whole-word occurrence, for a caller with names of its own.
inline std::string rename_fields(const std::string& message,
                                 const std::vector<std::pair<std::string, std::string>>& names) {
  const auto word = [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  };
  std::string out;
  for (std::size_t k = 0; k < message.size();) {
    bool renamed = false;
    if (k == 0 || !word(message[k - 1]))
      for (const auto& [member, name] : names) {
        const std::size_t end = k + member.size();
        if (message.compare(k, member.size(), member) == 0 &&
            (end == message.size() || !word(message[end]))) {
          out += name;
          k = end;
          renamed = true;
          break;
        }
      }
    if (!renamed) out += message[k++];
  }
  return out;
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
