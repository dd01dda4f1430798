#include "json_reader.hpp"

#include "input_file.hpp"

#include <algorithm>
#include <set>
#include <sstream>
#include <utility>

namespace spm::studies {

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] =
          std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1] ? 1u : 0u)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  for (const auto& c : candidates) {
    // the distance is at least the difference in length: a long word costs nothing
    const std::size_t gap =
        word.size() > c.size() ? word.size() - c.size() : c.size() - word.size();
    if (gap > limit) continue;
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best_d <= limit ? best : "";
}

namespace json_reader {

std::string num(double v) {
  std::ostringstream os;
  os.precision(15);
  os << v;
  return os.str();
}

std::string type_name(const json& j) {
  if (j.is_number_integer() || j.is_number_unsigned()) return "an integer";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_null()) return "null";
  if (j.is_array()) return "an array";
  return "an object";
}

namespace {

/// Appends `j` as dump() writes it, stopping once `out` holds more than `limit` bytes: a huge or
/// deeply nested value costs no more than its first `limit` bytes (each level writes one).
void dump_prefix(const json& j, std::string& out, std::size_t limit) {
  if (out.size() > limit) return;
  if (j.is_array()) {
    out += '[';
    bool first = true;
    for (const json& e : j) {
      if (out.size() > limit) return;
      if (!first) out += ',';
      first = false;
      dump_prefix(e, out, limit);
    }
    out += ']';
  } else if (j.is_object()) {
    out += '{';
    bool first = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (out.size() > limit) return;
      if (!first) out += ',';
      first = false;
      out += json(input::truncated(it.key(), limit)).dump();
      out += ':';
      dump_prefix(it.value(), out, limit);
    }
    out += '}';
  } else if (j.is_string()) {
    const auto& s = j.get_ref<const std::string&>();
    out +=
        json(input::truncated(s, limit + 1)).dump(-1, ' ', false, json::error_handler_t::replace);
  } else {
    out += j.dump();
  }
}

}  // namespace

std::string show(const json& j) {
  constexpr std::size_t kShown = 60;
  std::string s;
  dump_prefix(j, s, kShown);
  if (s.size() > kShown) s = input::truncated(s, kShown);
  return s;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (std::size_t k = 0; k < v.size(); ++k) s += (k ? sep : "") + v[k];
  return s;
}

// ---- Obj ----------------------------------------------------------------------------------

Obj::Obj(Ctx& ctx, const json* j, std::string path) : ctx_(ctx), j_(j), path_(std::move(path)) {
  if (j_ && !j_->is_object()) {
    ctx_.error(path_, "expected an object, got " + type_name(*j_) + " " + show(*j_));
    j_ = nullptr;
  }
}

const json* Obj::raw(const std::string& key) const {
  if (!j_) return nullptr;
  auto it = j_->find(key);
  return it == j_->end() ? nullptr : &*it;
}

const json* Obj::get(const std::string& key, bool required) {
  allowed_.push_back(key);
  if (!j_) return nullptr;
  const json* v = raw(key);
  if (!v && required) ctx_.error(at(key), "required key is missing");
  return v;
}

std::optional<double> Obj::number(const std::string& key, bool required, std::optional<double> def,
                                  double lo, double hi, bool open_lo, bool open_hi,
                                  const char* unit) {
  const json* v = get(key, required);
  if (!v) return def;
  if (!v->is_number()) {
    ctx_.error(at(key), "expected a number" + std::string(unit[0] ? " (" : "") + unit +
                            (unit[0] ? ")" : "") + ", got " + type_name(*v) + " " + show(*v));
    return std::nullopt;
  }
  const double x = v->get<double>();
  const ValueRange range{lo, hi, open_lo, open_hi};
  if (!range.contains(x)) {
    ctx_.error(at(key), out_of_range_message(show(*v), range, unit));
    return std::nullopt;
  }
  return x;
}

std::optional<long long> Obj::integer(const std::string& key, bool required,
                                      std::optional<long long> def, long long lo, long long hi) {
  const json* v = get(key, required);
  if (!v) return def;
  if (!v->is_number_integer() && !v->is_number_unsigned()) {
    ctx_.error(at(key), "expected an integer, got " + type_name(*v) + " " + show(*v));
    return std::nullopt;
  }
  const bool above =
      v->is_number_unsigned() && v->get<unsigned long long>() > static_cast<unsigned long long>(hi);
  const long long x = above ? hi : v->get<long long>();
  if (above || x < lo || x > hi) {
    ctx_.error(at(key), show(*v) + " is out of range: expected an integer in [" +
                            std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return std::nullopt;
  }
  return x;
}

std::optional<std::string> Obj::string(const std::string& key, bool required,
                                       std::optional<std::string> def) {
  const json* v = get(key, required);
  if (!v) return def;
  if (!v->is_string()) {
    ctx_.error(at(key), "expected a string, got " + type_name(*v) + " " + show(*v));
    return std::nullopt;
  }
  return v->get<std::string>();
}

std::optional<std::string> Obj::choice(const std::string& key, bool required,
                                       const std::vector<std::string>& choices,
                                       std::optional<std::string> def) {
  const auto s = string(key, required, def);
  if (!s || !has(key)) return s;
  if (std::find(choices.begin(), choices.end(), *s) == choices.end()) {
    std::string msg = "\"" + input::truncated(*s) + "\" is not one of " + join(choices);
    const std::string hint = did_you_mean(*s, choices);
    if (!hint.empty()) msg += " (did you mean \"" + hint + "\"?)";
    ctx_.error(at(key), msg);
    return std::nullopt;
  }
  return s;
}

void Obj::finish() {
  if (!j_) return;
  for (auto it = j_->begin(); it != j_->end(); ++it) {
    if (std::find(allowed_.begin(), allowed_.end(), it.key()) != allowed_.end()) continue;
    std::string msg = "unknown key";
    const std::string hint = did_you_mean(it.key(), allowed_);
    if (!hint.empty())
      msg += " (did you mean \"" + hint + "\"?)";
    else
      msg += "; allowed here: " + join(allowed_);
    ctx_.error(at(it.key()), msg);
  }
}

// ---- the document -------------------------------------------------------------------------

namespace {

/// Tracks the parser's position (one frame per open object or array) to name duplicate keys.
class DuplicateKeys {
 public:
  bool operator()(json::parse_event_t ev, const json& parsed) {
    switch (ev) {
      case json::parse_event_t::object_start:
        frames_.push_back(Frame{false, 0, {}, {}});
        break;
      case json::parse_event_t::array_start:
        frames_.push_back(Frame{true, 0, {}, {}});
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!frames_.empty()) frames_.pop_back();
        child_done();
        break;
      case json::parse_event_t::value:
        child_done();
        break;
      case json::parse_event_t::key:
        key(parsed.get<std::string>());
        break;
    }
    return true;
  }
  const std::vector<ConfigIssue>& duplicates() const { return duplicates_; }

 private:
  struct Frame {
    bool array;
    std::size_t index = 0;
    std::string key;
    std::set<std::string> keys;
  };
  void child_done() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
  }
  void key(std::string k) {
    Frame& f = frames_.back();
    f.key = std::move(k);
    if (f.keys.insert(f.key).second) return;
    std::string at;
    for (std::size_t i = 0; i + 1 < frames_.size(); ++i)
      at += "/" + (frames_[i].array ? std::to_string(frames_[i].index) : frames_[i].key);
    duplicates_.push_back({at + "/" + f.key, "the key appears twice in this object"});
  }
  std::vector<Frame> frames_;
  std::vector<ConfigIssue> duplicates_;
};

}  // namespace

std::string nesting_error(std::string_view text) {
  std::size_t depth = 0, line = 1, column = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (c == '\n') {
      ++line;
      column = 0;
    } else if ((static_cast<unsigned char>(c) & 0xC0u) != 0x80u) {
      ++column;  // counts characters, not UTF-8 continuation bytes
    }
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        return "arrays and objects nested deeper than " + std::to_string(kMaxJsonDepth) +
               " levels at line " + std::to_string(line) + ", column " + std::to_string(column) +
               "; the limit is " + std::to_string(kMaxJsonDepth);
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return "";
}

json parse_document(const std::string& text, const std::string& path) {
  // Before parsing: nlohmann's values are recursive (dump, destruction, comparison), so an
  // unbounded nesting would overflow the stack later; no real config nests beyond a few levels.
  if (const std::string deep = nesting_error(text); !deep.empty())
    throw ConfigError(path, {{"", "invalid JSON: " + deep}});
  DuplicateKeys dup;
  const json::parser_callback_t cb = [&](int, json::parse_event_t ev, json& parsed) {
    return dup(ev, parsed);
  };
  try {
    json doc = json::parse(text, cb);
    if (!dup.duplicates().empty()) throw ConfigError(path, dup.duplicates());
    return doc;
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    const auto p = what.find("parse error");
    // the message quotes the token last read, which may be long: cut it
    throw ConfigError(
        path, {{"", "invalid JSON: " +
                        input::truncated(p == std::string::npos ? what : what.substr(p), 300)}});
  } catch (const json::exception& e) {
    throw ConfigError(path, {{"", "invalid JSON: " + input::truncated(e.what(), 300)}});
  }
}

// ---- validate() issues --------------------------------------------------------------------

std::string config_message(const FieldIssue& issue, const json* written, const FieldKey& key,
                           const std::vector<FieldKey>& keys) {
  if (issue.range && written && written->is_number()) {
    const ValueRange range = issue.range->in_unit(key.scale);
    if (!range.contains(written->get<double>()))
      return out_of_range_message(show(*written), range, key.unit);
    return show(*written) + " " + key.unit + " in SI units: " + issue.message;
  }
  std::vector<std::pair<std::string, std::string>> names;
  for (const FieldKey& k : keys) names.emplace_back(k.field, k.key);
  return rename_fields(issue.message, names);
}

bool report_issues(Ctx& ctx, const Obj& block, const std::vector<FieldIssue>& issues,
                   const std::vector<FieldKey>& keys) {
  for (const FieldIssue& i : issues) {
    const auto k = std::find_if(keys.begin(), keys.end(),
                                [&](const FieldKey& fk) { return fk.field == i.field; });
    const FieldKey key = k != keys.end() ? *k : FieldKey{i.field, i.field, 1, ""};
    const json* written = block.raw(key.key);
    ctx.error(block.at(key.key), config_message(i, written, key, keys));
  }
  return !issues.empty();
}

}  // namespace json_reader
}  // namespace spm::studies
