// The generic layer under the study config (config.cpp holds only the study's schema): reading a
// JSON document with every problem collected under its JSON pointer — typed getters, unknown
// keys with a "did you mean" hint, duplicate keys — and mapping a library struct's validate()
// issues (spm/validation.hpp) to the config's keys and units.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "spm/studies/config.hpp"
#include "spm/validation.hpp"

namespace spm::studies::json_reader {

using json = nlohmann::json;

inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// A number in a message: up to 15 significant digits.
std::string num(double v);
/// "an integer", "a number", "a string", ... for "expected X, got TYPE VALUE".
std::string type_name(const json& j);
/// The value as the document writes it, cut to 60 characters ("..." marking the cut); only that
/// much of a value is ever serialized, however large or deep it is.
std::string show(const json& j);
std::string join(const std::vector<std::string>& v, const char* sep = ", ");

/// Error collector.
struct Ctx {
  std::vector<ConfigIssue> issues;
  std::vector<ConfigIssue> warnings;  ///< plausibility: almost always a unit mistake, not refused
  void error(const std::string& path, const std::string& msg) { issues.push_back({path, msg}); }
  void warn(const std::string& path, const std::string& msg) { warnings.push_back({path, msg}); }
};

/// Reads one JSON object, remembering which keys were read, to report the others as unknown.
class Obj {
 public:
  /// `j` null: an absent optional block (every getter returns its default); not an object: an
  /// error at `path`, and the same.
  Obj(Ctx& ctx, const json* j, std::string path);
  bool ok() const { return j_ != nullptr; }
  const std::string& path() const { return path_; }
  std::string at(const std::string& key) const { return path_ + "/" + key; }
  bool has(const std::string& key) const { return j_ && j_->contains(key); }
  /// The member as written, or nullptr; not a read (finish() still reports it unless read).
  const json* raw(const std::string& key) const;

  /// The member, or nullptr (an error when required).
  const json* get(const std::string& key, bool required);

  /// A finite number in [lo, hi] (open ends when `open_lo`, `open_hi`); `def` when optional and
  /// absent.
  std::optional<double> number(const std::string& key, bool required, std::optional<double> def,
                               double lo, double hi, bool open_lo, bool open_hi, const char* unit);
  /// Any finite number (the struct's validate() checks its range).
  std::optional<double> finite(const std::string& key, bool required, std::optional<double> def,
                               const char* unit) {
    return number(key, required, def, -kInf, kInf, true, true, unit);
  }
  std::optional<long long> integer(const std::string& key, bool required,
                                   std::optional<long long> def, long long lo, long long hi);
  std::optional<std::string> string(const std::string& key, bool required,
                                    std::optional<std::string> def = std::nullopt);
  /// One of `choices`.
  std::optional<std::string> choice(const std::string& key, bool required,
                                    const std::vector<std::string>& choices,
                                    std::optional<std::string> def = std::nullopt);
  /// Reports every key that no get() asked for.
  void finish();

 private:
  Ctx& ctx_;
  const json* j_;
  std::string path_;
  std::vector<std::string> allowed_;
};

/// A fixed-length array of finite numbers.
template <std::size_t N>
std::optional<std::array<double, N>> number_array(Ctx& ctx, const json* v, const std::string& path,
                                                  const char* unit) {
  if (!v) return std::nullopt;
  if (!v->is_array() || v->size() != N) {
    ctx.error(path, "expected an array of " + std::to_string(N) + " numbers (" + unit + "), got " +
                        type_name(*v) + " " + show(*v));
    return std::nullopt;
  }
  std::array<double, N> out{};
  bool ok = true;
  for (std::size_t k = 0; k < N; ++k) {
    const json& e = (*v)[k];
    if (!e.is_number() || !std::isfinite(e.get<double>())) {
      ctx.error(path + "/" + std::to_string(k), "expected a finite number (" + std::string(unit) +
                                                    "), got " + type_name(e) + " " + show(e));
      ok = false;
    } else {
      out[k] = e.get<double>();
    }
  }
  if (!ok) return std::nullopt;
  return out;
}

/// The deepest nesting of arrays and objects a document may have (real configs: about 5).
inline constexpr std::size_t kMaxJsonDepth = 256;

/// "", or the message for `text` nesting arrays and objects deeper than kMaxJsonDepth, with the
/// line and column of the first bracket too deep (a scan of the bytes, strings skipped).
std::string nesting_error(std::string_view text);

/// Parses `text` as JSON with duplicate keys as errors (JSON parsers silently keep the last).
/// Throws ConfigError for `path`: every duplicate under its pointer, or the parse error; a
/// nesting deeper than kMaxJsonDepth is refused before parsing.
json parse_document(const std::string& text, const std::string& path);

// ---- a library struct's validate() issues, in the config's names and units ----------------

/// A struct field as the config writes it: its key (a path under the block, "torsion_deg",
/// "working_mode/1") and, when the config's unit differs, `scale` struct units per config unit
/// (pi/180 for degrees) and that unit.
struct FieldKey {
  std::string field;  ///< the struct's member, as FieldIssue::field
  std::string key;
  double scale = 1;
  std::string unit = {};
};

/// The message of `issue` for a config: a range issue restated for the value as `written`
/// (which is in `key`'s unit) with the range in that unit — or, when the written value lies in
/// it (refused only after the unit conversion), "WRITTEN UNIT in SI units: " the library's
/// message; any other issue the library's message, the fields it names renamed to their keys.
std::string config_message(const FieldIssue& issue, const json* written, const FieldKey& key,
                           const std::vector<FieldKey>& keys);

/// Reports each of `issues` at the key of `block` that `keys` give its field (unlisted: the
/// field's own name), in config_message's words. Returns whether there was any.
bool report_issues(Ctx& ctx, const Obj& block, const std::vector<FieldIssue>& issues,
                   const std::vector<FieldKey>& keys);

}  // namespace spm::studies::json_reader
