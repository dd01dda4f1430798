#include "spm/studies/config.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <regex>
#include <set>
#include <sstream>

#include "spm/paper.hpp"
#include "spm/studies/csv_trajectory.hpp"

namespace spm::studies {

using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMaxSamples = 10'000'000;
constexpr double kMaxSweepPoints = 1'000'000;
constexpr double kMaxWorkspaceSamples = 10'000'000;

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

std::string show(const json& j) {
  std::string s = j.dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (std::size_t k = 0; k < v.size(); ++k) s += (k ? sep : "") + v[k];
  return s;
}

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
  Obj(Ctx& ctx, const json* j, std::string path) : ctx_(ctx), j_(j), path_(std::move(path)) {
    if (j_ && !j_->is_object()) {
      ctx_.error(path_, "expected an object, got " + type_name(*j_) + " " + show(*j_));
      j_ = nullptr;
    }
  }
  bool ok() const { return j_ != nullptr; }
  const std::string& path() const { return path_; }
  std::string at(const std::string& key) const { return path_ + "/" + key; }
  bool has(const std::string& key) const { return j_ && j_->contains(key); }

  /// The member, or nullptr (an error when required).
  const json* get(const std::string& key, bool required) {
    allowed_.push_back(key);
    if (!j_) return nullptr;
    auto it = j_->find(key);
    if (it == j_->end()) {
      if (required) ctx_.error(at(key), "required key is missing");
      return nullptr;
    }
    return &*it;
  }

  /// A finite number in [lo, hi] (open ends when `open`); `def` when optional and absent.
  std::optional<double> number(const std::string& key, bool required, std::optional<double> def,
                               double lo, double hi, bool open_lo, bool open_hi, const char* unit) {
    const json* v = get(key, required);
    if (!v) return def;
    if (!v->is_number()) {
      ctx_.error(at(key), "expected a number" + std::string(unit[0] ? " (" : "") + unit +
                              (unit[0] ? ")" : "") + ", got " + type_name(*v) + " " + show(*v));
      return std::nullopt;
    }
    const double x = v->get<double>();
    const bool bad_lo = open_lo ? !(x > lo) : !(x >= lo);
    const bool bad_hi = open_hi ? !(x < hi) : !(x <= hi);
    if (!std::isfinite(x) || bad_lo || bad_hi) {
      std::string range;
      if (hi == kInf)
        range = open_lo ? "> " + num(lo) : ">= " + num(lo);
      else if (lo == -kInf)
        range = open_hi ? "< " + num(hi) : "<= " + num(hi);
      else
        range = std::string(open_lo ? "(" : "[") + num(lo) + ", " + num(hi) + (open_hi ? ")" : "]");
      ctx_.error(at(key), show(*v) + " is out of range: expected a finite number " + range +
                              (unit[0] ? " " : "") + unit);
      return std::nullopt;
    }
    return x;
  }
  std::optional<double> finite(const std::string& key, bool required, std::optional<double> def,
                               const char* unit) {
    return number(key, required, def, -kInf, kInf, true, true, unit);
  }

  std::optional<long long> integer(const std::string& key, bool required,
                                   std::optional<long long> def, long long lo, long long hi) {
    const json* v = get(key, required);
    if (!v) return def;
    if (!v->is_number_integer() && !v->is_number_unsigned()) {
      ctx_.error(at(key), "expected an integer, got " + type_name(*v) + " " + show(*v));
      return std::nullopt;
    }
    if (v->is_number_unsigned() &&
        v->get<unsigned long long>() > static_cast<unsigned long long>(hi)) {
      ctx_.error(at(key), show(*v) + " is out of range: expected an integer in [" +
                              std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return std::nullopt;
    }
    const long long x = v->get<long long>();
    if (x < lo || x > hi) {
      ctx_.error(at(key), show(*v) + " is out of range: expected an integer in [" +
                              std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return std::nullopt;
    }
    return x;
  }

  std::optional<std::string> string(const std::string& key, bool required,
                                    std::optional<std::string> def = std::nullopt) {
    const json* v = get(key, required);
    if (!v) return def;
    if (!v->is_string()) {
      ctx_.error(at(key), "expected a string, got " + type_name(*v) + " " + show(*v));
      return std::nullopt;
    }
    return v->get<std::string>();
  }

  /// One of `choices`.
  std::optional<std::string> choice(const std::string& key, bool required,
                                    const std::vector<std::string>& choices,
                                    std::optional<std::string> def = std::nullopt) {
    const auto s = string(key, required, def);
    if (!s || !has(key)) return s;
    if (std::find(choices.begin(), choices.end(), *s) == choices.end()) {
      std::string msg = "\"" + *s + "\" is not one of " + join(choices);
      const std::string hint = did_you_mean(*s, choices);
      if (!hint.empty()) msg += " (did you mean \"" + hint + "\"?)";
      ctx_.error(at(key), msg);
      return std::nullopt;
    }
    return s;
  }

  /// Reports every key that no get() asked for.
  void finish() {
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

 private:
  Ctx& ctx_;
  const json* j_;
  std::string path_;
  std::vector<std::string> allowed_;
};

/// A fixed-length array of numbers.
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

using optim::design_keys;
using optim::DesignKey;
using optim::find_design_key;

/// Fills `p` (SI) and `resolved` (config units, as written, with the defaults).
void parse_design(Ctx& ctx, Obj& design, DesignParams& p, json& resolved) {
  resolved = json::object();
  for (const auto& k : design_keys()) {
    const auto v = design.number(k.key, true, std::nullopt, k.lo, k.hi, true, k.open_hi, k.unit);
    if (v) {
      p.*k.member = *v * k.scale;
      resolved[k.key] = *v;
    }
  }
  if (const json* m = design.get("working_mode", false)) {
    const std::string path = design.at("working_mode");
    if (!m->is_array() || m->size() != 3) {
      ctx.error(path, "expected an array of 3 modes, each 1 or -1, got " + type_name(*m) + " " +
                          show(*m));
    } else {
      for (int i = 0; i < 3; ++i) {
        const json& e = (*m)[static_cast<std::size_t>(i)];
        if (!e.is_number_integer() || (e.get<long long>() != 1 && e.get<long long>() != -1))
          ctx.error(path + "/" + std::to_string(i), "expected 1 or -1, got " + show(e));
        else
          p.mode[static_cast<std::size_t>(i)] = static_cast<int>(e.get<long long>());
      }
    }
  }
  if (const auto xi = number_array<3>(ctx, design.get("theta_reference_deg", false),
                                      design.at("theta_reference_deg"), "deg"))
    for (int i = 0; i < 3; ++i)
      p.theta_reference[static_cast<std::size_t>(i)] = (*xi)[static_cast<std::size_t>(i)] * kDeg;
  resolved["working_mode"] = {p.mode[0], p.mode[1], p.mode[2]};
  const json* xi_raw =
      design.has("theta_reference_deg") ? design.get("theta_reference_deg", false) : nullptr;
  resolved["theta_reference_deg"] = xi_raw && xi_raw->is_array() ? *xi_raw : json{0.0, 0.0, 0.0};
  design.finish();
}

std::optional<HarmonicTerm> parse_term(Ctx& ctx, const json* j, const std::string& path) {
  Obj t(ctx, j, path);
  if (!t.ok()) return std::nullopt;
  HarmonicTerm term;
  const auto fn = t.choice("fn", true, {"sin", "cos"});
  const auto a = t.finite("amplitude_rad", true, std::nullopt, "rad");
  const auto w = t.finite("omega_rad_per_s", true, std::nullopt, "rad/s");
  const auto ph = t.finite("phase_rad", false, 0.0, "rad");
  t.finish();
  if (!fn || !a || !w || !ph) return std::nullopt;
  term.fn = *fn == "sin" ? HarmonicTerm::Fn::Sin : HarmonicTerm::Fn::Cos;
  term.amplitude = *a;
  term.omega = *w;
  term.phase = *ph;
  return term;
}

json term_json(const HarmonicTerm& t) {
  return {{"fn", t.fn == HarmonicTerm::Fn::Sin ? "sin" : "cos"},
          {"amplitude_rad", t.amplitude},
          {"omega_rad_per_s", t.omega},
          {"phase_rad", t.phase}};
}

std::optional<HarmonicAngle> parse_angle(Ctx& ctx, const json* j, const std::string& path) {
  if (!j) return std::nullopt;
  if (!j->is_object()) {
    ctx.error(path, "expected an object (one term, or {\"offset_rad\", \"terms\"}), got " +
                        type_name(*j) + " " + show(*j));
    return std::nullopt;
  }
  HarmonicAngle angle;
  if (!j->contains("terms") && !j->contains("offset_rad")) {
    const auto t = parse_term(ctx, j, path);
    if (!t) return std::nullopt;
    angle.terms.push_back(*t);
    return angle;
  }
  Obj o(ctx, j, path);
  const auto off = o.finite("offset_rad", false, 0.0, "rad");
  const json* terms = o.get("terms", true);
  o.finish();
  bool ok = off.has_value();
  if (terms) {
    if (!terms->is_array()) {
      ctx.error(o.at("terms"),
                "expected an array of terms, got " + type_name(*terms) + " " + show(*terms));
      ok = false;
    } else {
      for (std::size_t k = 0; k < terms->size(); ++k) {
        const auto t = parse_term(ctx, &(*terms)[k], o.at("terms") + "/" + std::to_string(k));
        if (t)
          angle.terms.push_back(*t);
        else
          ok = false;
      }
    }
  } else {
    ok = false;
  }
  if (!ok) return std::nullopt;
  angle.offset = *off;
  return angle;
}

void check_grid(Ctx& ctx, const std::string& path, const TimeGrid& g) {
  if (!(g.t_end > g.t_start)) {
    ctx.error(path + "/t_end_s",
              num(g.t_end) + " must be greater than t_start_s = " + num(g.t_start));
    return;
  }
  const double n = (g.t_end - g.t_start) / g.dt + 1;
  if (n > kMaxSamples)
    ctx.error(path + "/dt_s", num(g.dt) + " s gives " + num(std::floor(n)) +
                                  " samples over [t_start_s, t_end_s]; the limit is 10000000");
  else if (g.dt > g.t_end - g.t_start)
    ctx.error(path + "/dt_s", num(g.dt) + " s is larger than the span [" + num(g.t_start) + ", " +
                                  num(g.t_end) + "] s: the trajectory would be one sample");
  else if (g.size() < TimeGrid::kMinSamples)
    ctx.error(path + "/dt_s", num(g.dt) + " s gives " + std::to_string(g.size()) +
                                  " samples over [" + num(g.t_start) + ", " + num(g.t_end) +
                                  "] s; at least 3 are needed (peaks, RMS and the rate checks "
                                  "need a path)");
}

void parse_trajectory(Ctx& ctx, Obj& tr, const std::string& base_dir, TrajectoryConfig& out,
                      json& resolved) {
  const auto kind = tr.choice("kind", true, {"harmonic_zxz", "csv", "csv_quaternion"});
  const auto t0 = tr.finite("t_start_s", kind && *kind == "harmonic_zxz", std::nullopt, "s");
  const auto t1 = tr.finite("t_end_s", kind && *kind == "harmonic_zxz", std::nullopt, "s");
  const auto dt = tr.number("dt_s", true, std::nullopt, 0, kInf, true, false, "s");
  resolved = json::object();
  if (!kind) {
    tr.finish();
    return;
  }
  resolved["kind"] = *kind;
  if (*kind == "harmonic_zxz") {
    out.kind = TrajectoryConfig::Kind::Harmonic;
    const char* names[3] = {"psi", "phi", "delta"};
    for (int a = 0; a < 3; ++a) {
      const auto ang = parse_angle(ctx, tr.get(names[a], true), tr.at(names[a]));
      if (!ang) continue;
      out.harmonic[static_cast<std::size_t>(a)] = *ang;
      json terms = json::array();
      for (const auto& t : ang->terms) terms.push_back(term_json(t));
      resolved[names[a]] = {{"offset_rad", ang->offset}, {"terms", terms}};
    }
    tr.finish();
    if (t0 && t1 && dt) {
      out.grid = TimeGrid{*t0, *t1, *dt};
      check_grid(ctx, tr.path(), out.grid);
    }
  } else {
    const bool quaternion = *kind == "csv_quaternion";
    out.kind = quaternion ? TrajectoryConfig::Kind::CsvQuaternion : TrajectoryConfig::Kind::Csv;
    const auto file = tr.string("file", true);
    tr.finish();
    if (!file) return;
    fs::path p(*file);
    if (p.is_relative()) p = fs::path(base_dir) / p;
    out.csv_file = p.lexically_normal().string();
    resolved["file"] = out.csv_file;
    try {
      const std::vector<double> t =
          quaternion ? read_quaternion_csv(out.csv_file).t : read_euler_csv(out.csv_file).t;
      const std::string ms = milliseconds_warning(t);
      if (!ms.empty()) ctx.warn(tr.at("file"), out.csv_file + ": " + ms);
      const double a = t0.value_or(t.front()), b = t1.value_or(t.back());
      if (t0 && *t0 < t.front())
        ctx.error(tr.at("t_start_s"),
                  num(*t0) + " s is before the file's first time " + num(t.front()) + " s");
      if (t1 && *t1 > t.back())
        ctx.error(tr.at("t_end_s"),
                  num(*t1) + " s is after the file's last time " + num(t.back()) + " s");
      if (dt) {
        out.grid = TimeGrid{a, b, *dt};
        check_grid(ctx, tr.path(), out.grid);
      }
    } catch (const CsvError& e) {
      ctx.error(e.where(), e.message() + " (trajectory file of " + tr.at("file") + ")");
    }
  }
  resolved["t_start_s"] = out.grid.t_start;
  resolved["t_end_s"] = out.grid.t_end;
  resolved["dt_s"] = out.grid.dt;
}

/// The numeric design key `key`, or an error at `path` (with a "did you mean" hint).
const DesignKey* design_key_or_error(Ctx& ctx, const std::string& key, const std::string& path) {
  const DesignKey* dk = find_design_key(key);
  if (dk) return dk;
  std::string msg = "\"" + key + "\" is not a numeric design key";
  const std::string hint = did_you_mean(key, numeric_design_keys());
  msg += hint.empty() ? "; one of " + join(numeric_design_keys())
                      : " (did you mean \"" + hint + "\"?)";
  ctx.error(path, msg);
  return nullptr;
}

std::vector<std::string> metric_names() {
  std::vector<std::string> n;
  for (const MetricDef* m : optim::optimizable_metrics()) n.emplace_back(m->name);
  return n;
}

std::optional<std::string> metric_choice(Ctx& ctx, Obj& o) {
  const auto m = o.string("metric", true);
  if (!m) return m;
  if (!optim::find_optimizable(*m)) {
    std::string msg = "\"" + *m + "\" is not a metric that can be optimized or bounded; one of " +
                      join(metric_names());
    const std::string hint = did_you_mean(*m, metric_names());
    if (!hint.empty()) msg = "\"" + *m + "\" is not a metric (did you mean \"" + hint + "\"?)";
    ctx.error(o.at("metric"), msg);
    return std::nullopt;
  }
  return m;
}

/// An "algorithm" block (optimize studies, and each Pareto method's subproblems).
json parse_algorithm(Ctx& ctx, const json* block, const std::string& path, OptimizeConfig& oc) {
  Obj al(ctx, block, path);
  json jal = json::object();
  if (al.ok()) {
    std::vector<std::string> names;
    for (const auto& a : optim::algorithms()) names.push_back(a.name);
    const auto name = al.choice("name", true, names);
    optim::SolverOptions& so = oc.solver;
    const bool ipopt = name && *name == "ipopt";
    if (al.has("max_evals") && al.has("maxeval"))
      ctx.error(al.at("maxeval"), "give max_evals or its NLopt name maxeval, not both");
    const auto max_evals = al.has("maxeval")
                               ? al.integer("maxeval", false, so.max_evals, 1, 100000000)
                               : al.integer("max_evals", false, so.max_evals, 1, 100000000);
    if (!al.has("maxeval"))
      al.get("maxeval", false);
    else
      al.get("max_evals", false);
    const auto starts = al.integer("starts", false, 1, 1, 1000);
    const auto seed = al.integer("seed", false, 1, 0, std::numeric_limits<long long>::max());
    const auto ctol = al.number("constraint_tol", false, oc.constraint_tol, 0, 1, false, false, "");
    const auto maxtime = al.number("maxtime", false, 0.0, 0, kInf, false, false, "s");
    // NLopt-only and Ipopt-only keys: an error when given for the other solver.
    auto only = [&](const char* key, bool for_ipopt) {
      if (name && al.has(key) && for_ipopt != ipopt)
        ctx.error(al.at(key), std::string("applies to ") +
                                  (for_ipopt ? "ipopt" : "NLopt algorithms") + " only, not " +
                                  *name);
    };
    only("xtol_rel", false);
    only("ftol_rel", false);
    only("population", false);
    only("tol", true);
    only("max_iter", true);
    only("hessian_approximation", true);
    only("print_level", true);
    const auto xtol = al.number("xtol_rel", false, so.xtol_rel, 0, 1, false, false, "");
    const auto ftol = al.number("ftol_rel", false, so.ftol_rel, 0, 1, false, false, "");
    const auto pop = al.integer("population", false, 0, 0, 1000000);
    const auto tol = al.number("tol", false, so.tol, 0, 1, true, false, "");
    const auto max_iter = al.integer("max_iter", false, so.max_iter, 0, 100000000);
    const auto hess =
        al.choice("hessian_approximation", false, {"limited-memory"}, so.hessian_approximation);
    const auto pl = al.integer("print_level", false, so.print_level, 0,
                               5);  // Ipopt 3.11 crashes above 5 in restoration output
    const json* extra = al.get("options", false);
    al.finish();
    if (name) so.algorithm = *name;
    if (max_evals) so.max_evals = static_cast<int>(*max_evals);
    if (starts) oc.starts = static_cast<int>(*starts);
    if (seed) oc.seed = static_cast<std::uint64_t>(*seed);
    if (ctol) oc.constraint_tol = *ctol;
    if (maxtime) so.maxtime = *maxtime;
    if (xtol) so.xtol_rel = *xtol;
    if (ftol) so.ftol_rel = *ftol;
    if (pop) so.population = static_cast<int>(*pop);
    if (tol) so.tol = *tol;
    if (max_iter) so.max_iter = static_cast<int>(*max_iter);
    if (hess) so.hessian_approximation = *hess;
    if (pl) so.print_level = static_cast<int>(*pl);
    json jextra = json::object();
    if (extra && !extra->is_object()) {
      ctx.error(al.at("options"),
                "expected an object of solver options by name, got " + show(*extra));
    } else if (extra) {
      for (auto it = extra->begin(); it != extra->end(); ++it) {
        const json& v = it.value();
        if (v.is_number_integer())
          so.extra.push_back({it.key(), static_cast<long long>(v.get<long long>())});
        else if (v.is_number() && std::isfinite(v.get<double>()))
          so.extra.push_back({it.key(), v.get<double>()});
        else if (v.is_string() && ipopt)
          so.extra.push_back({it.key(), v.get<std::string>()});
        else {
          ctx.error(al.at("options") + "/" + it.key(),
                    "expected a finite number" + std::string(ipopt ? " or a string" : "") +
                        ", got " + type_name(v) + " " + show(v));
          continue;
        }
        if (ipopt)
          if (const auto why =
                  optim::check_ipopt_option(so.extra.back().first, so.extra.back().second))
            ctx.error(al.at("options") + "/" + it.key(), *why);
        jextra[it.key()] = v;
      }
    }
    jal = {{"name", so.algorithm}, {"max_evals", so.max_evals},           {"starts", oc.starts},
           {"seed", oc.seed},      {"constraint_tol", oc.constraint_tol}, {"maxtime", so.maxtime},
           {"options", jextra}};
    if (ipopt) {
      jal["tol"] = so.tol;
      jal["max_iter"] = so.max_iter;
      jal["hessian_approximation"] = so.hessian_approximation;
      jal["print_level"] = so.print_level;
    } else {
      jal["xtol_rel"] = so.xtol_rel;
      jal["ftol_rel"] = so.ftol_rel;
      jal["population"] = so.population;
    }
  }
  return jal;
}

/// study.variables (optimize and Pareto studies).
void parse_variables(Ctx& ctx, Obj& study, json& jstudy, std::vector<optim::Variable>& variables) {
  // variables: {"key": [lo, hi], ...}
  const json* vars = study.get("variables", true);
  const std::string vpath = study.at("variables");
  json jvars = json::object();
  if (vars && (!vars->is_object() || vars->empty())) {
    ctx.error(vpath, "expected an object of design keys, each [lo, hi], got " + show(*vars));
  } else if (vars) {
    for (auto it = vars->begin(); it != vars->end(); ++it) {
      const std::string kpath = vpath + "/" + it.key();
      const optim::DesignKey* dk = design_key_or_error(ctx, it.key(), kpath);
      if (!dk) continue;
      const auto b = number_array<2>(ctx, &it.value(), kpath, dk->unit);
      if (!b) continue;
      const double lo = (*b)[0], hi = (*b)[1];
      if (!(hi > lo)) {
        ctx.error(kpath, "[" + num(lo) + ", " + num(hi) + "] is " +
                             (hi == lo ? "empty" : "inverted") +
                             ": expected [lo, hi] with lo < hi");
        continue;
      }
      if (!(lo > dk->lo) || (dk->open_hi ? !(hi < dk->hi) : !(hi <= dk->hi))) {
        ctx.error(kpath, "[" + num(lo) + ", " + num(hi) + "] leaves the key's range (" +
                             num(dk->lo) + ", " + num(dk->hi) + (dk->open_hi ? ")" : "]") + " " +
                             dk->unit);
        continue;
      }
      variables.push_back({it.key(), lo, hi});
      jvars[it.key()] = {lo, hi};
    }
  }
  jstudy["variables"] = jvars;
}

/// study.constraints (optimize and Pareto studies).
void parse_constraints(Ctx& ctx, Obj& study, json& jstudy, std::vector<optim::Bound>& constraints) {
  // constraints
  const json* cons = study.get("constraints", false);
  json jcons = json::array();
  if (cons && !cons->is_array()) {
    ctx.error(study.at("constraints"),
              "expected an array of {\"metric\", \"min\" and/or \"max\"}, got " + show(*cons));
  } else if (cons) {
    for (std::size_t c = 0; c < cons->size(); ++c) {
      Obj co(ctx, &(*cons)[c], study.at("constraints") + "/" + std::to_string(c));
      if (!co.ok()) continue;
      const auto m = metric_choice(ctx, co);
      const auto mn = co.finite("min", false, std::nullopt, "");
      const auto mx = co.finite("max", false, std::nullopt, "");
      co.finish();
      if (!co.has("min") && !co.has("max")) {
        ctx.error(co.path(), "needs \"min\", \"max\" or both");
        continue;
      }
      if (mn && mx && !(*mx >= *mn)) {
        ctx.error(co.path(), "min " + num(*mn) + " is above max " + num(*mx));
        continue;
      }
      if (!m) continue;
      constraints.push_back({*m, mn, mx});
      json jc = {{"metric", *m}};
      if (mn) jc["min"] = *mn;
      if (mx) jc["max"] = *mx;
      jcons.push_back(jc);
    }
  }
  jstudy["constraints"] = jcons;
}

OptimizeConfig parse_optimize(Ctx& ctx, Obj& study, json& jstudy) {
  OptimizeConfig oc;
  parse_variables(ctx, study, jstudy, oc.variables);
  // objective
  Obj obj(ctx, study.get("objective", true), study.at("objective"));
  if (obj.ok()) {
    const auto m = metric_choice(ctx, obj);
    const auto sense = obj.choice("sense", false, {"min", "max"}, "min");
    obj.finish();
    if (m) oc.objective = *m;
    if (sense) oc.maximize = *sense == "max";
    jstudy["objective"] = {{"metric", oc.objective}, {"sense", oc.maximize ? "max" : "min"}};
  }
  parse_constraints(ctx, study, jstudy, oc.constraints);
  // algorithm
  jstudy["algorithm"] =
      parse_algorithm(ctx, study.get("algorithm", true), study.at("algorithm"), oc);
  return oc;
}

/// What optimize and Pareto studies share that needs the design and the workspace: each free
/// key's start (the design block's value) inside its bounds, and gci bounded only with a
/// workspace.
void check_problem(Ctx& ctx, const StudyConfig& cfg, const std::vector<optim::Variable>& variables,
                   const std::vector<optim::Bound>& constraints) {
  for (const auto& v : variables) {
    const double x0 = get_design_key(cfg.design, v.key);
    if (!(x0 >= v.lo && x0 <= v.hi))
      ctx.error("/study/variables/" + v.key, "the start " + num(x0) + " (/design/" + v.key +
                                                 ") is outside [" + num(v.lo) + ", " + num(v.hi) +
                                                 "]");
  }
  for (std::size_t c = 0; c < constraints.size(); ++c) {
    const MetricDef* mi = optim::find_optimizable(constraints[c].metric);
    if (mi && mi->needs_workspace && !cfg.workspace)
      ctx.error("/study/constraints/" + std::to_string(c) + "/metric",
                std::string(mi->name) + " needs a \"workspace\" block");
  }
}

/// Checks that need the design and the workspace: starts inside bounds, gci, the algorithm.
void check_optimize(Ctx& ctx, const StudyConfig& cfg) {
  const OptimizeConfig& oc = *cfg.optimize;
  check_problem(ctx, cfg, oc.variables, oc.constraints);
  if (oc.variables.size() > 8) ctx.error("/study/variables", "at most 8 design keys can be free");
  const MetricDef* obj = optim::find_optimizable(oc.objective);
  if (obj && obj->needs_workspace && !cfg.workspace)
    ctx.error("/study/objective/metric", std::string(obj->name) + " needs a \"workspace\" block");
  const optim::AlgorithmInfo* a = optim::find_algorithm(oc.solver.algorithm);
  if (a && obj) {
    optim::ProblemSpec spec;
    spec.objective = oc.objective;
    spec.maximize = oc.maximize;
    spec.constraints = oc.constraints;
    optim::Formulation f;
    if (const auto why = optim::choose_formulation(spec, *a, f))
      ctx.error("/study/algorithm/name", *why);
  }
}

/// Every number under `v` (a number, an array of them, a sweep axis's from/to) with its path.
void numbers_in(const json& v, const std::string& path,
                std::vector<std::pair<std::string, double>>& out) {
  if (v.is_number()) {
    out.push_back({path, v.get<double>()});
  } else if (v.is_array()) {
    for (std::size_t i = 0; i < v.size(); ++i)
      numbers_in(v[i], path + "/" + std::to_string(i), out);
  } else if (v.is_object()) {
    for (const char* k : {"from", "to"})
      if (v.contains(k)) numbers_in(v[k], path + "/" + k, out);
  }
}

/// Plausibility warnings over the whole document: values of a key that are almost always a unit
/// mistake. Never errors: a 2-degree cone or a 10 m robot can be meant.
void plausibility(Ctx& ctx, const json& v, const std::string& path) {
  if (v.is_array()) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (v[i].is_object() || v[i].is_array())
        plausibility(ctx, v[i], path + "/" + std::to_string(i));
    return;
  }
  if (!v.is_object()) return;
  for (auto it = v.begin(); it != v.end(); ++it) {
    const std::string& key = it.key();
    const std::string at = path + "/" + key;
    std::vector<std::pair<std::string, double>> nums;
    numbers_in(it.value(), at, nums);
    for (const auto& [p, x] : nums) {
      if (!std::isfinite(x)) continue;
      if (key.ends_with("_deg") && x != 0 && std::abs(x) < 3)
        ctx.warn(p, num(x) + " degrees is under 3 degrees: was it meant in radians?");
      if (key == "amplitude_rad" && std::abs(x) > 2 * std::numbers::pi)
        ctx.warn(p, num(x) + " rad is more than a full turn (2 pi): was it meant in degrees?");
      if (key == "radius_m" && x > 5)
        ctx.warn(p, num(x) + " m is a sphere over 5 m in radius: was it meant in mm or cm?");
      if ((key == "proximal_density_kg_per_m" || key == "distal_density_kg_per_m") && x > 0 &&
          (x < 1e-3 || x > 100))
        ctx.warn(p, num(x) +
                        " kg/m is far outside metal and plastic links (about 0.001 to 100 "
                        "kg/m, 1 mm^2 to 100 cm^2 sections): is it a volume density?");
      if (key == "platform_density_kg_per_m3" && x > 0 && (x < 100 || x > 25000))
        ctx.warn(p, num(x) +
                        " kg/m^3 is far outside metals and plastics (about 900 to 20000 "
                        "kg/m^3)");
    }
    if (it.value().is_object() || it.value().is_array()) plausibility(ctx, it.value(), at);
  }
}

ParetoMethodConfig parse_method(Ctx& ctx, const json* block, const std::string& path) {
  ParetoMethodConfig mc;
  Obj mo(ctx, block, path);
  if (!mo.ok()) return mc;
  const auto name = mo.choice("name", true, {"nnc", "epsilon_constraint", "weighted_sum", "nsga2"});
  if (name) mc.name = *name;
  const bool nsga = name && *name == "nsga2";
  const auto points =
      mo.integer(nsga ? "population" : "points", false, nsga ? 40 : 21, nsga ? 8 : 2, 10000);
  mo.get(nsga ? "points" : "population", false);
  if (mo.has(nsga ? "points" : "population"))
    ctx.error(mo.at(nsga ? "points" : "population"),
              nsga ? "nsga2 takes \"population\", not \"points\""
                   : "\"population\" is for nsga2; this method takes \"points\"");
  const auto spp = mo.integer("starts_per_point", false, 1, 1, 100);
  const auto anchor = mo.integer("anchor_starts", false, std::nullopt, 1, 100);
  if (nsga && mo.has("anchor_starts"))
    ctx.error(mo.at("anchor_starts"),
              "nsga2 has no anchors: \"anchor_starts\" is for nnc, "
              "epsilon_constraint and weighted_sum");
  const auto seed = mo.integer("seed", false, 1, 0, std::numeric_limits<long long>::max());
  const auto gens = mo.integer("generations", false, 50, 1, 100000);
  if (!nsga && mo.has("generations"))
    ctx.error(mo.at("generations"), "\"generations\" is for nsga2 only");
  json jal;
  if (!nsga) {
    jal = parse_algorithm(ctx, mo.get("algorithm", true), mo.at("algorithm"), mc.algorithm);
  } else if (mo.has("algorithm")) {
    mo.get("algorithm", false);
    ctx.error(mo.at("algorithm"),
              "nsga2 is its own algorithm (pagmo's NSGA-II): no \"algorithm\" block");
  }
  mo.finish();
  if (points) mc.points = static_cast<int>(*points);
  if (spp) mc.starts_per_point = static_cast<int>(*spp);
  if (anchor) mc.anchor_starts = static_cast<int>(*anchor);
  if (seed) mc.seed = static_cast<std::uint64_t>(*seed);
  if (gens) mc.generations = static_cast<int>(*gens);
  mc.resolved = {{"name", mc.name}, {"seed", mc.seed}};
  if (nsga) {
    mc.resolved["population"] = mc.points;
    mc.resolved["generations"] = mc.generations;
  } else {
    mc.resolved["points"] = mc.points;
    mc.resolved["starts_per_point"] = mc.starts_per_point;
    mc.resolved["anchor_starts"] = mc.anchor_starts.value_or(mc.starts_per_point + 3);
    mc.resolved["algorithm"] = jal;
  }
  return mc;
}

ParetoConfig parse_pareto(Ctx& ctx, Obj& study, json& jstudy) {
  ParetoConfig pc;
  parse_variables(ctx, study, jstudy, pc.variables);
  const json* objs = study.get("objectives", true);
  json jobjs = json::array();
  if (objs && (!objs->is_array() || objs->size() < 2 || objs->size() > 3)) {
    ctx.error(study.at("objectives"),
              "expected an array of two or three {\"metric\", \"sense\"}, got " + show(*objs));
  } else if (objs) {
    for (std::size_t i = 0; i < objs->size(); ++i) {
      Obj o(ctx, &(*objs)[i], study.at("objectives") + "/" + std::to_string(i));
      if (!o.ok()) continue;
      const auto m = metric_choice(ctx, o);
      const auto sense = o.choice("sense", false, {"min", "max"}, "min");
      o.finish();
      if (!m || !sense) continue;
      for (const auto& prev : pc.objectives)
        if (prev.metric == *m) ctx.error(o.at("metric"), "\"" + *m + "\" is already an objective");
      pc.objectives.push_back({*m, *sense == "max"});
      jobjs.push_back({{"metric", *m}, {"sense", *sense}});
    }
  }
  jstudy["objectives"] = jobjs;
  parse_constraints(ctx, study, jstudy, pc.constraints);
  const bool one = study.has("method"), many = study.has("methods");
  if (one == many)
    ctx.error(study.at("method"),
              "give \"method\" (one) or \"methods\" (a list), exactly one of them");
  json jm = json::array();
  if (one) {
    pc.methods.push_back(parse_method(ctx, study.get("method", false), study.at("method")));
    pc.methods.back().path = study.at("method");
    jm.push_back(pc.methods.back().resolved);
  } else {
    study.get("method", false);
  }
  if (many) {
    const json* ms = study.get("methods", false);
    if (!ms->is_array() || ms->empty()) {
      ctx.error(study.at("methods"), "expected a non-empty array of methods, got " + show(*ms));
    } else {
      for (std::size_t k = 0; k < ms->size(); ++k) {
        pc.methods.push_back(
            parse_method(ctx, &(*ms)[k], study.at("methods") + "/" + std::to_string(k)));
        pc.methods.back().path = study.at("methods") + "/" + std::to_string(k);
        jm.push_back(pc.methods.back().resolved);
      }
    }
  } else {
    study.get("methods", false);
  }
  jstudy["methods"] = jm;
  if (study.has("reference_point")) {
    const json* r = study.get("reference_point", false);
    if (!r->is_array() || (objs && objs->is_array() && r->size() != objs->size())) {
      ctx.error(study.at("reference_point"), "expected one number per objective, got " + show(*r));
    } else {
      std::vector<double> ref;
      for (std::size_t i = 0; i < r->size(); ++i) {
        if (!(*r)[i].is_number() || !std::isfinite((*r)[i].get<double>())) {
          ctx.error(study.at("reference_point") + "/" + std::to_string(i),
                    "expected a finite number, got " + show((*r)[i]));
          continue;
        }
        ref.push_back((*r)[i].get<double>());
      }
      if (ref.size() == r->size()) {
        pc.reference_point = ref;
        jstudy["reference_point"] = ref;
      }
    }
  } else {
    study.get("reference_point", false);
  }
  return pc;
}

void check_pareto(Ctx& ctx, const StudyConfig& cfg) {
  const ParetoConfig& pc = *cfg.pareto;
  check_problem(ctx, cfg, pc.variables, pc.constraints);
  for (std::size_t i = 0; i < pc.objectives.size(); ++i) {
    const MetricDef* mi = optim::find_optimizable(pc.objectives[i].metric);
    if (mi && mi->needs_workspace && !cfg.workspace)
      ctx.error("/study/objectives/" + std::to_string(i) + "/metric",
                std::string(mi->name) + " needs a \"workspace\" block");
  }
  optim::ProblemSpec base;
  base.constraints = pc.constraints;
  for (std::size_t k = 0; k < pc.methods.size(); ++k) {
    const ParetoMethodConfig& mc = pc.methods[k];
    if (mc.name == "nsga2" || pc.objectives.size() < 2) continue;
    const optim::AlgorithmInfo* a = optim::find_algorithm(mc.algorithm.solver.algorithm);
    if (!a) continue;
    const std::string at = mc.path + "/algorithm/name";
    if (const auto why = optim::check_pareto_algorithm(base, pc.objectives, *a))
      ctx.error(at, *why);
    // NNC minimizes the last objective and bounds it from below on its normal: a gradient-based
    // solver needs that one smooth.
    const MetricDef* last = optim::find_optimizable(pc.objectives.back().metric);
    if (a->gradient && mc.name == "nnc" && last && last->kind != MetricKind::Sum)
      ctx.error(at,
                "nnc minimizes the last objective and its normal constraints weigh it negatively: "
                "with the "
                "gradient-based " +
                    a->name + " the last objective must be smooth (list " +
                    pc.objectives.back().metric + " earlier)");
  }
}

}  // namespace

ConfigError::ConfigError(std::string file, std::vector<ConfigIssue> issues)
    : std::runtime_error([&] {
        std::string s;
        for (const auto& i : issues) s += file + ": " + i.str() + "\n";
        return s;
      }()),
      file_(std::move(file)),
      issues_(std::move(issues)) {}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  return best_d <= limit ? best : "";
}

json design_to_json(const DesignParams& p) {
  json d = json::object();
  for (const auto& k : design_keys()) d[k.key] = p.*k.member / k.scale;
  d["working_mode"] = {p.mode[0], p.mode[1], p.mode[2]};
  d["theta_reference_deg"] = {p.theta_reference[0] / kDeg, p.theta_reference[1] / kDeg,
                              p.theta_reference[2] / kDeg};
  return d;
}

StudyConfig parse_config(const json& doc, const std::string& config_path,
                         const std::string& base_dir) {
  Ctx ctx;
  StudyConfig cfg;
  cfg.config_path = config_path;
  Obj root(ctx, &doc, "");
  if (!root.ok()) throw ConfigError(config_path, ctx.issues);
  json resolved = json::object();

  // study
  Obj study(ctx, root.get("study", true), "/study");
  const auto kind = study.choice("kind", true, {"evaluate", "sweep", "optimize", "pareto"});
  std::string stem = fs::path(config_path).stem().string();
  for (char& c : stem)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') c = '_';
  if (stem.empty() || stem.find_first_not_of('.') == std::string::npos) stem = "study";
  const auto name = study.string("name", false, stem);
  if (name && (!std::regex_match(*name, std::regex("[A-Za-z0-9_.-]{1,100}")) ||
               name->find_first_not_of('.') == std::string::npos))
    ctx.error(study.at("name"),
              "\"" + *name +
                  "\" must be 1-100 characters of letters, digits, '_', '.', '-', not only dots "
                  "(it names the output folder)");
  if (name) cfg.name = *name;
  if (kind)
    cfg.kind = *kind == "sweep"      ? StudyKind::Sweep
               : *kind == "optimize" ? StudyKind::Optimize
               : *kind == "pareto"   ? StudyKind::Pareto
                                     : StudyKind::Evaluate;
  const auto threads = study.integer("threads", false, 0, 0, 512);
  if (threads) cfg.threads = static_cast<int>(*threads);
  json jstudy = {{"kind", kind.value_or("?")}, {"name", cfg.name}, {"threads", cfg.threads}};
  if (kind && *kind == "sweep") {
    const json* vary = study.get("vary", true);
    const std::string vpath = study.at("vary");
    if (vary && (!vary->is_object() || vary->empty() || vary->size() > 2)) {
      ctx.error(
          vpath,
          "expected an object of one or two design keys, each {\"from\", \"to\", \"steps\"}, got " +
              show(*vary));
    } else if (vary) {
      double points = 1;
      json jvary = json::object();
      for (auto it = vary->begin(); it != vary->end(); ++it) {
        const std::string kpath = vpath + "/" + it.key();
        const DesignKey* dk = design_key_or_error(ctx, it.key(), kpath);
        if (!dk) continue;
        Obj ax(ctx, &it.value(), kpath);
        if (!ax.ok()) continue;
        const auto from =
            ax.number("from", true, std::nullopt, dk->lo, dk->hi, true, dk->open_hi, dk->unit);
        const auto to =
            ax.number("to", true, std::nullopt, dk->lo, dk->hi, true, dk->open_hi, dk->unit);
        const auto steps = ax.integer("steps", true, std::nullopt, 1, 100000);
        ax.finish();
        if (!from || !to || !steps) continue;
        if (*steps > 1 && !(*to > *from))
          ctx.error(kpath + "/to",
                    num(*to) + " must be greater than from = " + num(*from) + " when steps > 1");
        points *= static_cast<double>(*steps);
        cfg.sweep.push_back(SweepAxis{it.key(), *from, *to, static_cast<int>(*steps)});
        jvary[it.key()] = {{"from", *from}, {"to", *to}, {"steps", *steps}};
      }
      if (points > kMaxSweepPoints)
        ctx.error(vpath, num(points) + " grid points exceed the limit of 1000000");
      jstudy["vary"] = jvary;
    }
  }
  if (kind && *kind == "optimize") cfg.optimize = parse_optimize(ctx, study, jstudy);
  if (kind && *kind == "pareto") cfg.pareto = parse_pareto(ctx, study, jstudy);
  study.finish();
  resolved["study"] = jstudy;

  // design and gravity
  Obj design(ctx, root.get("design", true), "/design");
  json jdesign = json::object();
  if (design.ok()) parse_design(ctx, design, cfg.design, jdesign);
  if (const auto g =
          number_array<3>(ctx, root.get("gravity_m_per_s2", false), "/gravity_m_per_s2", "m/s^2")) {
    cfg.design.gravity = Eigen::Vector3d((*g)[0], (*g)[1], (*g)[2]);
    for (std::size_t k = 0; k < 3; ++k)
      if (std::abs((*g)[k]) > 1e4)
        ctx.error("/gravity_m_per_s2/" + std::to_string(k),
                  num((*g)[k]) + " is out of range: expected |g| <= 10000 m/s^2");
  }
  resolved["design"] = jdesign;
  resolved["gravity_m_per_s2"] = {cfg.design.gravity[0], cfg.design.gravity[1],
                                  cfg.design.gravity[2]};

  // trajectory
  Obj tr(ctx, root.get("trajectory", true), "/trajectory");
  json jtr;
  if (tr.ok()) parse_trajectory(ctx, tr, base_dir, cfg.trajectory, jtr);
  resolved["trajectory"] = jtr;

  // evaluation options
  Obj ev(ctx, root.get("evaluation", false), "/evaluation");
  if (ev.ok()) {
    // The JSON's types here; the ranges are EvalOptions::validate()'s, mapped to JSON paths.
    const auto st = ev.finite("serial_tol", false, cfg.eval.serial_tol, "");
    const auto pt = ev.finite("parallel_tol", false, cfg.eval.parallel_tol, "");
    const auto sp = ev.finite("split_sin_phi_tol", false, cfg.eval.split_sin_phi_tol, "");
    const auto bj = ev.finite("branch_jump_tol", false, cfg.eval.branch_jump_tol_rad, "rad");
    ev.finish();
    if (st) cfg.eval.serial_tol = *st;
    if (pt) cfg.eval.parallel_tol = *pt;
    if (sp) cfg.eval.split_sin_phi_tol = *sp;
    if (bj) cfg.eval.branch_jump_tol_rad = *bj;
    for (const FieldIssue& i : cfg.eval.validate())
      ctx.error(ev.at(i.field == "branch_jump_tol_rad" ? "branch_jump_tol" : i.field), i.message);
  }
  resolved["evaluation"] = {{"serial_tol", cfg.eval.serial_tol},
                            {"parallel_tol", cfg.eval.parallel_tol},
                            {"split_sin_phi_tol", cfg.eval.split_sin_phi_tol},
                            {"branch_jump_tol", cfg.eval.branch_jump_tol_rad}};

  // workspace
  if (root.has("workspace")) {
    Obj ws(ctx, root.get("workspace", false), "/workspace");
    if (ws.ok()) {
      WorkspaceRegion r;
      const auto tilt = ws.number("tilt_max_deg", true, std::nullopt, 0, 180, false, false, "deg");
      const auto tor =
          number_array<2>(ctx, ws.get("torsion_deg", false), ws.at("torsion_deg"), "deg");
      const auto n =
          ws.integer("samples", false, 1000, 1, static_cast<long long>(kMaxWorkspaceSamples));
      ws.finish();
      if (tor && !((*tor)[1] >= (*tor)[0]))
        ctx.error(ws.at("torsion_deg"),
                  "[" + num((*tor)[0]) + ", " + num((*tor)[1]) + "] must have lo <= hi");
      if (tilt && n) {
        r.tilt_max = *tilt * kDeg;
        if (tor) {
          r.torsion_lo = (*tor)[0] * kDeg;
          r.torsion_hi = (*tor)[1] * kDeg;
        }
        r.samples = static_cast<std::size_t>(*n);
        cfg.workspace = r;
        resolved["workspace"] = {{"tilt_max_deg", *tilt},
                                 {"torsion_deg", tor ? json{(*tor)[0], (*tor)[1]} : json{0.0, 0.0}},
                                 {"samples", *n}};
      }
    }
  }
  // report
  {
    const DesignParams paper = paper_design();
    const auto close = [](double a, double b) { return std::abs(a - b) <= 1e-12; };
    const bool paper_geometry =
        close(cfg.design.alpha1, paper.alpha1) && close(cfg.design.alpha2, paper.alpha2) &&
        close(cfg.design.beta, paper.beta) && close(cfg.design.gamma, paper.gamma);
    bool paper_trajectory = cfg.trajectory.kind == TrajectoryConfig::Kind::Harmonic;
    const auto pa = HarmonicTrajectory::paper().angles();
    for (int a = 0; a < 3 && paper_trajectory; ++a) {
      const HarmonicAngle &x = cfg.trajectory.harmonic[static_cast<std::size_t>(a)],
                          &y = pa[static_cast<std::size_t>(a)];
      paper_trajectory = x.offset == y.offset && x.terms.size() == y.terms.size();
      for (std::size_t k = 0; k < x.terms.size() && paper_trajectory; ++k)
        paper_trajectory =
            x.terms[k].fn == y.terms[k].fn && x.terms[k].amplitude == y.terms[k].amplitude &&
            x.terms[k].omega == y.terms[k].omega && x.terms[k].phase == y.terms[k].phase;
    }
    cfg.paper_findings = paper_geometry && paper_trajectory;
    if (root.has("report")) {
      Obj rep(ctx, root.get("report", false), "/report");
      if (rep.ok()) {
        const json* pf = rep.get("paper_findings", false);
        if (pf && !pf->is_boolean())
          ctx.error(rep.at("paper_findings"),
                    "expected true or false (show the paper's findings checked for this design), "
                    "got " +
                        show(*pf));
        else if (pf)
          cfg.paper_findings = pf->get<bool>();
        rep.finish();
      }
    }
    resolved["report"] = {{"paper_findings", cfg.paper_findings}};
  }
  if (cfg.optimize) check_optimize(ctx, cfg);
  if (cfg.pareto) check_pareto(ctx, cfg);
  root.get("$schema", false);  // tolerated, ignored
  if (const json* c = root.get("comment", false); c && !c->is_string())
    ctx.error("/comment", "expected a string (free text), got " + type_name(*c));
  root.finish();

  // The core's own validation, as a backstop (messages mapped to config keys).
  if (ctx.issues.empty()) {
    const auto errors = validate(cfg.design);
    for (const auto& e : errors) ctx.error("/design", e);
    if (errors.empty()) try {
        const Model m(cfg.design);  // derived masses and inertias must be finite
      } catch (const DesignError& e) {
        for (const auto& msg : e.errors()) ctx.error("/design", msg);
      }
  }
  if (!ctx.issues.empty()) throw ConfigError(config_path, ctx.issues);
  plausibility(ctx, doc, "");
  cfg.resolved = resolved;
  cfg.warnings = std::move(ctx.warnings);
  return cfg;
}

StudyConfig parse_config_text(const std::string& text, const std::string& config_path,
                              const std::string& base_dir) {
  const std::string& path = config_path;
  json doc;
  // Duplicate keys (which JSON parsers silently resolve, last one wins) are errors here.
  struct Frame {
    bool array;
    std::size_t index = 0;
    std::string key;
    std::set<std::string> keys;
  };
  std::vector<Frame> frames;
  std::vector<ConfigIssue> duplicates;
  auto child_done = [&] {
    if (!frames.empty() && frames.back().array) ++frames.back().index;
  };
  const json::parser_callback_t cb = [&](int, json::parse_event_t ev, json& parsed) {
    switch (ev) {
      case json::parse_event_t::object_start:
        frames.push_back(Frame{false, 0, {}, {}});
        break;
      case json::parse_event_t::array_start:
        frames.push_back(Frame{true, 0, {}, {}});
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!frames.empty()) frames.pop_back();
        child_done();
        break;
      case json::parse_event_t::value:
        child_done();
        break;
      case json::parse_event_t::key: {
        Frame& f = frames.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) {
          std::string at;
          for (std::size_t i = 0; i + 1 < frames.size(); ++i)
            at += "/" + (frames[i].array ? std::to_string(frames[i].index) : frames[i].key);
          duplicates.push_back({at + "/" + f.key, "the key appears twice in this object"});
        }
        break;
      }
    }
    return true;
  };
  try {
    doc = json::parse(text, cb);
    if (!duplicates.empty()) throw ConfigError(path, duplicates);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    const auto p = what.find("parse error");
    throw ConfigError(path,
                      {{"", "invalid JSON: " + (p == std::string::npos ? what : what.substr(p))}});
  } catch (const json::exception& e) {
    throw ConfigError(path, {{"", std::string("invalid JSON: ") + e.what()}});
  }
  return parse_config(doc, path, base_dir);
}

json warnings_json(const StudyConfig& cfg) {
  json a = json::array();
  for (const auto& w : cfg.warnings) a.push_back({{"path", w.path}, {"message", w.message}});
  return a;
}

StudyConfig load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, {{"", "cannot open the config file"}});
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path, {{"", "cannot read the config file"}});
  const fs::path base = fs::absolute(fs::path(path)).parent_path();
  return parse_config_text(text.str(), path, base.string());
}

std::unique_ptr<Trajectory> make_trajectory(const TrajectoryConfig& t) {
  if (t.kind == TrajectoryConfig::Kind::Harmonic)
    return std::make_unique<HarmonicTrajectory>(t.harmonic);
  if (t.kind == TrajectoryConfig::Kind::CsvQuaternion) {
    QuaternionSamples s = read_quaternion_csv(t.csv_file);
    return std::make_unique<QuaternionTrajectory>(std::move(s.t), std::move(s.q));
  }
  EulerSamples s = read_euler_csv(t.csv_file);
  return std::make_unique<SplineTrajectory>(std::move(s.t), std::move(s.x));
}

}  // namespace spm::studies
