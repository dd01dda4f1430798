#include "spm/studies/config.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <regex>
#include <sstream>

#include "input_file.hpp"
#include "json_reader.hpp"
#include "spm/gradient.hpp"
#include "spm/paper.hpp"
#include "spm/studies/csv_trajectory.hpp"

namespace spm::studies {

using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

using json_reader::Ctx;
using json_reader::FieldKey;
using json_reader::join;
using json_reader::kInf;
using json_reader::num;
using json_reader::number_array;
using json_reader::Obj;
using json_reader::report_issues;
using json_reader::show;
using json_reader::type_name;

constexpr double kDeg = std::numbers::pi / 180.0;

using optim::design_keys;
using optim::DesignKey;
using optim::find_design_key;

/// The design keys the design block gives as scalars of its own (the others are under
/// "payload" and "actuator_inertia_kg_m2", or are optional).
bool design_block_scalar(const std::string& key) {
  return key != "payload_mass_kg" && key != "actuator_inertia_kg_m2";
}

/// The design block's keys of DesignParams' fields (spm::validate's field names).
const std::vector<FieldKey>& design_field_keys() {
  static const std::vector<FieldKey> keys = [] {
    std::vector<FieldKey> k;
    for (const auto& d : design_keys())
      if (design_block_scalar(d.key))
        k.push_back(
            {design_fields()[static_cast<std::size_t>(d.index)].name, d.key, d.scale, d.unit});
    for (int i = 0; i < 3; ++i) {
      const std::string n = std::to_string(i);
      k.push_back({"mode[" + n + "]", "working_mode/" + n});
      k.push_back({"theta_reference[" + n + "]", "theta_reference_deg/" + n, kDeg, "deg"});
    }
    return k;
  }();
  return keys;
}

/// design.working_mode: each 1 or -1 (an integer that spm::validate accepts).
void parse_working_mode(Ctx& ctx, Obj& design, DesignParams& p) {
  const json* m = design.get("working_mode", false);
  if (!m) return;
  const std::string path = design.at("working_mode");
  if (!m->is_array() || m->size() != 3) {
    ctx.error(path,
              "expected an array of 3 modes, each 1 or -1, got " + type_name(*m) + " " + show(*m));
    return;
  }
  for (int i = 0; i < 3; ++i) {
    const json& e = (*m)[static_cast<std::size_t>(i)];
    constexpr int lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
    const bool is_int =
        e.is_number_unsigned()  ? e.get<unsigned long long>() <= static_cast<unsigned long long>(hi)
        : e.is_number_integer() ? e.get<long long>() >= lo && e.get<long long>() <= hi
                                : false;
    if (!is_int) {
      ctx.error(path + "/" + std::to_string(i), "expected 1 or -1, got " + show(e));
      continue;
    }
    p.mode[static_cast<std::size_t>(i)] = static_cast<int>(e.get<long long>());
    report_issues(ctx, design, issues_of(validate(p), "mode[" + std::to_string(i) + "]"),
                  design_field_keys());
  }
}

/// The design block's keys of the payload's and the actuators' fields.
const std::vector<FieldKey>& payload_field_keys() {
  static const std::vector<FieldKey> keys = [] {
    std::vector<FieldKey> k = {{"payload_mass", "payload/mass_kg", 1, "kg"},
                               {"payload_inertia", "payload/inertia_kg_m2"}};
    for (int r = 0; r < 3; ++r) {
      const std::string n = std::to_string(r);
      k.push_back({"payload_com[" + n + "]", "payload/com_m/" + n, 1, "m"});
      k.push_back({"actuator_inertia[" + n + "]", "actuator_inertia_kg_m2/" + n, 1, "kg m^2"});
      for (int c = 0; c < 3; ++c)
        k.push_back({"payload_inertia[" + n + "][" + std::to_string(c) + "]",
                     "payload/inertia_kg_m2/" + n + "/" + std::to_string(c), 1, "kg m^2"});
    }
    return k;
  }();
  return keys;
}

/// The issues of spm::validate(p) whose field starts with `prefix`.
std::vector<FieldIssue> issues_from(const DesignParams& p, const std::string& prefix) {
  std::vector<FieldIssue> out;
  for (const FieldIssue& i : validate(p))
    if (i.field.rfind(prefix, 0) == 0) out.push_back(i);
  return out;
}

/// The design block's payload, actuator_inertia_kg_m2 and link_layers of `p`, into `d`.
void carried_to_json(const DesignParams& p, json& d) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r)
    rows.push_back({p.payload_inertia(r, 0), p.payload_inertia(r, 1), p.payload_inertia(r, 2)});
  d["payload"] = {{"mass_kg", p.payload_mass},
                  {"com_m", {p.payload_com[0], p.payload_com[1], p.payload_com[2]}},
                  {"inertia_kg_m2", rows}};
  d["actuator_inertia_kg_m2"] = {p.actuator_inertia[0], p.actuator_inertia[1],
                                 p.actuator_inertia[2]};
  d["link_layers"] = to_string(p.link_layers);
}

/// design.payload {mass_kg, com_m, inertia_kg_m2} (optional: none) and
/// design.actuator_inertia_kg_m2 [I1, I2, I3] (optional: zeros); their rules are spm::validate's.
void parse_payload(Ctx& ctx, Obj& design, DesignParams& p, json& resolved) {
  if (design.has("payload")) {
    Obj pl(ctx, design.get("payload", false), design.at("payload"));
    if (pl.ok()) {
      const auto m = pl.finite("mass_kg", true, std::nullopt, "kg");
      const auto c = number_array<3>(ctx, pl.get("com_m", false), pl.at("com_m"), "m");
      const json* I = pl.get("inertia_kg_m2", false);
      bool inertia_ok = true;
      if (I && (!I->is_array() || I->size() != 3)) {
        ctx.error(pl.at("inertia_kg_m2"),
                  "expected a 3 x 3 matrix (an array of 3 rows of 3 numbers, kg m^2), got " +
                      type_name(*I) + " " + show(*I));
        inertia_ok = false;
      } else if (I) {
        for (std::size_t r = 0; r < 3; ++r)
          if (const auto row = number_array<3>(
                  ctx, &(*I)[r], pl.at("inertia_kg_m2") + "/" + std::to_string(r), "kg m^2"))
            for (std::size_t k = 0; k < 3; ++k)
              p.payload_inertia(static_cast<int>(r), static_cast<int>(k)) = (*row)[k];
          else
            inertia_ok = false;
      }
      pl.finish();
      if (m) p.payload_mass = *m;
      if (c) p.payload_com = Eigen::Vector3d((*c)[0], (*c)[1], (*c)[2]);
      if (m && (c || !pl.has("com_m")) && inertia_ok)
        report_issues(ctx, design, issues_from(p, "payload"), payload_field_keys());
    }
  }
  if (const auto a = number_array<3>(ctx, design.get("actuator_inertia_kg_m2", false),
                                     design.at("actuator_inertia_kg_m2"), "kg m^2")) {
    for (std::size_t i = 0; i < 3; ++i) p.actuator_inertia[i] = (*a)[i];
    report_issues(ctx, design, issues_from(p, "actuator_inertia"), payload_field_keys());
  }
  const auto layers = design.choice("link_layers", false, {"single", "nested"}, "single");
  if (layers) p.link_layers = *layers == "nested" ? LinkLayers::Nested : LinkLayers::Single;
  carried_to_json(p, resolved);
}

/// Fills `p` (SI) and `resolved` (config units, as written, with the defaults). Each number is
/// checked as it is read, by spm::validate (its issues with that field).
void parse_design(Ctx& ctx, Obj& design, DesignParams& p, json& resolved) {
  resolved = json::object();
  for (const auto& k : design_keys()) {
    if (!design_block_scalar(k.key)) continue;
    const auto v = design.finite(k.key, true, std::nullopt, k.unit);
    if (!v) continue;
    set_design_key(p, k.key, *v);
    resolved[k.key] = *v;
    report_issues(ctx, design, issues_of(validate(p), design_fields()[k.index].name),
                  design_field_keys());
  }
  parse_working_mode(ctx, design, p);
  if (const auto xi = number_array<3>(ctx, design.get("theta_reference_deg", false),
                                      design.at("theta_reference_deg"), "deg"))
    for (int i = 0; i < 3; ++i)
      p.theta_reference[static_cast<std::size_t>(i)] = (*xi)[static_cast<std::size_t>(i)] * kDeg;
  resolved["working_mode"] = {p.mode[0], p.mode[1], p.mode[2]};
  const json* xi_raw =
      design.has("theta_reference_deg") ? design.get("theta_reference_deg", false) : nullptr;
  resolved["theta_reference_deg"] = xi_raw && xi_raw->is_array() ? *xi_raw : json{0.0, 0.0, 0.0};
  parse_payload(ctx, design, p, resolved);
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

/// The trajectory block's keys of TimeGrid's fields.
const std::vector<FieldKey> kGridKeys = {
    {"t_start", "t_start_s", 1, "s"}, {"t_end", "t_end_s", 1, "s"}, {"dt", "dt_s", 1, "s"}};

/// dt_s: a finite number TimeGrid::validate accepts as a step (checked as it is read, so that it
/// is reported even when the grid cannot be formed).
std::optional<double> parse_dt(Ctx& ctx, Obj& tr) {
  auto dt = tr.finite("dt_s", true, std::nullopt, "s");
  if (!dt) return dt;
  TimeGrid g;
  g.dt = *dt;
  if (report_issues(ctx, tr, issues_of(g.validate(), "dt"), kGridKeys)) dt.reset();
  return dt;
}

void parse_trajectory(Ctx& ctx, Obj& tr, const std::string& base_dir, TrajectoryConfig& out,
                      json& resolved) {
  const auto kind = tr.choice("kind", true, {"harmonic_zxz", "csv", "csv_quaternion"});
  const auto t0 = tr.finite("t_start_s", kind && *kind == "harmonic_zxz", std::nullopt, "s");
  const auto t1 = tr.finite("t_end_s", kind && *kind == "harmonic_zxz", std::nullopt, "s");
  const auto dt = parse_dt(ctx, tr);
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
      report_issues(ctx, tr, out.grid.validate(), kGridKeys);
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
    if (!input::valid_utf8(out.csv_file)) {  // written into the result files' JSON
      ctx.error(tr.at("file"), "the trajectory file's path " + input::printable(out.csv_file) +
                                   " is not valid UTF-8 (it is written into the result files): "
                                   "rename the file or folder");
      return;
    }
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
        report_issues(ctx, tr, out.grid.validate(), kGridKeys);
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
  std::string msg = "\"" + input::truncated(key) + "\" is not a numeric design key";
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
    std::string msg = "\"" + input::truncated(*m) +
                      "\" is not a metric that can be optimized or bounded; one of " +
                      join(metric_names());
    const std::string hint = did_you_mean(*m, metric_names());
    if (!hint.empty())
      msg = "\"" + input::truncated(*m) + "\" is not a metric (did you mean \"" + hint + "\"?)";
    ctx.error(o.at("metric"), msg);
    return std::nullopt;
  }
  return m;
}

/// algorithm.options: solver options by name, as JSON types (NLopt numbers; Ipopt numbers or
/// strings). SolverOptions::validate() checks them (Ipopt's by its option table). Returns them as
/// read.
json parse_solver_options(Ctx& ctx, const Obj& al, const json* extra, bool ipopt,
                          optim::SolverOptions& so) {
  json jextra = json::object();
  if (extra && !extra->is_object()) {
    ctx.error(al.at("options"),
              "expected an object of solver options by name, got " + show(*extra));
    return jextra;
  }
  if (!extra) return jextra;
  for (auto it = extra->begin(); it != extra->end(); ++it) {
    const json& v = it.value();
    if (v.is_number_integer())
      so.extra.push_back({it.key(), static_cast<long long>(v.get<long long>())});
    else if (v.is_number() && std::isfinite(v.get<double>()))
      so.extra.push_back({it.key(), v.get<double>()});
    else if (v.is_string() && ipopt)
      so.extra.push_back({it.key(), v.get<std::string>()});
    else {
      ctx.error(al.at("options") + "/" + it.key(), "expected a finite number" +
                                                       std::string(ipopt ? " or a string" : "") +
                                                       ", got " + type_name(v) + " " + show(v));
      continue;
    }
    jextra[it.key()] = v;
  }
  return jextra;
}

/// The algorithm block as resolved: the solver's own keys only.
json algorithm_json(const OptimizeConfig& oc, bool ipopt, const json& jextra) {
  const optim::SolverOptions& so = oc.solver;
  json jal = {
      {"name", so.algorithm}, {"max_evals", so.max_evals},           {"starts", oc.starts},
      {"seed", oc.seed},      {"constraint_tol", oc.constraint_tol}, {"maxtime", so.maxtime},
      {"options", jextra}};
  if (ipopt) {
    jal["tol"] = so.ipopt.tol;
    jal["max_iter"] = so.ipopt.max_iter;
    jal["hessian_approximation"] = so.ipopt.hessian_approximation;
    jal["print_level"] = so.ipopt.print_level;
  } else {
    jal["xtol_rel"] = so.nlopt.xtol_rel;
    jal["ftol_rel"] = so.nlopt.ftol_rel;
    jal["population"] = so.nlopt.population;
  }
  return jal;
}

/// An int-sized integer (its range is the struct's validate()'s).
std::optional<int> int_key(Obj& o, const std::string& key, int def) {
  const auto v =
      o.integer(key, false, def, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
  if (!v) return std::nullopt;
  return static_cast<int>(*v);
}

/// An "algorithm" block (optimize studies, and each Pareto method's subproblems): the JSON's
/// types here; the ranges are SolverOptions', MultiStartOptions' and ProblemSpec's validate()'s,
/// mapped to the block's keys.
json parse_algorithm(Ctx& ctx, const json* block, const std::string& path, OptimizeConfig& oc) {
  Obj al(ctx, block, path);
  if (!al.ok()) return json::object();
  std::vector<std::string> names;
  for (const auto& a : optim::algorithms()) names.push_back(a.name);
  const auto name = al.choice("name", true, names);
  optim::SolverOptions& so = oc.solver;
  const bool ipopt = name && *name == "ipopt";
  if (al.has("max_evals") && al.has("maxeval"))
    ctx.error(al.at("maxeval"), "give max_evals or its NLopt name maxeval, not both");
  const std::string evals_key = al.has("maxeval") ? "maxeval" : "max_evals";
  const auto max_evals = int_key(al, evals_key, so.max_evals);
  al.get(evals_key == "maxeval" ? "max_evals" : "maxeval", false);
  const auto starts = int_key(al, "starts", 1);
  const auto seed = al.integer("seed", false, 1, 0, std::numeric_limits<long long>::max());
  const auto ctol = al.finite("constraint_tol", false, oc.constraint_tol, "");
  const auto maxtime = al.finite("maxtime", false, 0.0, "s");
  // NLopt-only and Ipopt-only keys: an error when given for the other solver.
  auto only = [&](const char* key, bool for_ipopt) {
    if (name && al.has(key) && for_ipopt != ipopt)
      ctx.error(al.at(key), std::string("applies to ") +
                                (for_ipopt ? "ipopt" : "NLopt algorithms") + " only, not " + *name);
  };
  for (const char* k : {"xtol_rel", "ftol_rel", "population"}) only(k, false);
  for (const char* k : {"tol", "max_iter", "hessian_approximation", "print_level"}) only(k, true);
  const auto xtol = al.finite("xtol_rel", false, so.nlopt.xtol_rel, "");
  const auto ftol = al.finite("ftol_rel", false, so.nlopt.ftol_rel, "");
  const auto pop = int_key(al, "population", so.nlopt.population);
  const auto tol = al.finite("tol", false, so.ipopt.tol, "");
  const auto max_iter = int_key(al, "max_iter", so.ipopt.max_iter);
  const auto hess = al.string("hessian_approximation", false, so.ipopt.hessian_approximation);
  const auto pl = int_key(al, "print_level", so.ipopt.print_level);
  const json* extra = al.get("options", false);
  al.finish();
  if (!name) return json::object();
  so.algorithm = *name;
  if (max_evals) so.max_evals = *max_evals;
  if (starts) oc.starts = *starts;
  if (seed) oc.seed = static_cast<std::uint64_t>(*seed);
  if (ctol) oc.constraint_tol = *ctol;
  if (maxtime) so.maxtime = *maxtime;
  if (xtol) so.nlopt.xtol_rel = *xtol;
  if (ftol) so.nlopt.ftol_rel = *ftol;
  if (pop) so.nlopt.population = *pop;
  if (tol) so.ipopt.tol = *tol;
  if (max_iter) so.ipopt.max_iter = *max_iter;
  if (hess) so.ipopt.hessian_approximation = *hess;
  if (pl) so.ipopt.print_level = *pl;
  const json jextra = parse_solver_options(ctx, al, extra, ipopt, so);
  std::vector<FieldKey> keys = {{"algorithm", "name"},
                                {"max_evals", evals_key},
                                {"maxtime", "maxtime", 1, "s"},
                                {"nlopt.xtol_rel", "xtol_rel"},
                                {"nlopt.ftol_rel", "ftol_rel"},
                                {"nlopt.population", "population"},
                                {"ipopt.tol", "tol"},
                                {"ipopt.max_iter", "max_iter"},
                                {"ipopt.hessian_approximation", "hessian_approximation"},
                                {"ipopt.print_level", "print_level"}};
  for (const auto& [key, v] : so.extra) keys.push_back({"extra/" + key, "options/" + key});
  report_issues(ctx, al, so.validate(), keys);
  optim::MultiStartOptions ms;
  ms.starts = oc.starts;
  report_issues(ctx, al, ms.validate(), {});
  optim::ProblemSpec tol_only;
  tol_only.constraint_tol = oc.constraint_tol;
  report_issues(ctx, al, issues_of(tol_only.validate(), "constraint_tol"), {});
  return algorithm_json(oc, ipopt, jextra);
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
      // Their order and the key's range: ProblemSpec::validate (check_problem).
      const double lo = (*b)[0], hi = (*b)[1];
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
      // A bound given and its order: ProblemSpec::validate (check_problem).
      if (!m || (co.has("min") && !mn) || (co.has("max") && !mx)) continue;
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

/// ProblemSpec::validate()'s field of an optimize or Pareto study as its JSON pointer, or empty
/// for a field the study block does not hold (the trajectory's samples).
std::string problem_path(const std::string& field, const std::string& objective_path) {
  if (field == "objective/metric") return objective_path;
  if (field.rfind("variables", 0) == 0 || field.rfind("constraints", 0) == 0)
    return "/study/" + field;
  return "";
}

/// What optimize and Pareto studies share: ProblemSpec::validate() on the study's problem (its
/// design, free keys, constraints and whether it has a workspace), with each objective in turn,
/// its fields mapped to the study's keys. An issue under a path already reported (a key the
/// parse refused) is not restated.
void check_problem(Ctx& ctx, const StudyConfig& cfg, const std::vector<optim::Variable>& variables,
                   const std::vector<optim::Bound>& constraints,
                   const std::vector<std::pair<std::string, std::string>>& objectives) {
  optim::ProblemSpec spec;
  spec.base = cfg.design;
  spec.variables = variables;
  spec.constraints = constraints;
  if (cfg.workspace) spec.orientations = std::make_shared<const std::vector<Eigen::Matrix3d>>();
  const std::vector<std::pair<std::string, std::string>> names = {
      {"base", "/design"}, {"orientations", "a \"workspace\" block"}};
  auto reported = [&](const std::string& path) {
    for (const ConfigIssue& i : ctx.issues)
      if (path == i.path || path.rfind(i.path + "/", 0) == 0) return true;
    return false;
  };
  const std::size_t runs = std::max<std::size_t>(1, objectives.size());
  for (std::size_t k = 0; k < runs; ++k) {
    spec.objective = k < objectives.size() ? objectives[k].first : "";
    for (const FieldIssue& i : spec.validate()) {
      const bool objective = i.field == "objective/metric";
      if (objective ? k >= objectives.size() : k > 0) continue;  // each issue once
      const std::string path = problem_path(i.field, objective ? objectives[k].second : "");
      if (path.empty() || reported(path)) continue;
      ctx.error(path, rename_fields(i.message, names));
    }
  }
}

/// Checks that need the design and the workspace: starts inside bounds, gci, the algorithm.
void check_optimize(Ctx& ctx, const StudyConfig& cfg) {
  const OptimizeConfig& oc = *cfg.optimize;
  check_problem(ctx, cfg, oc.variables, oc.constraints,
                {{oc.objective, "/study/objective/metric"}});
  const MetricDef* obj = optim::find_optimizable(oc.objective);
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

/// The hybrid method's defaults: what a Pareto study without `method` or `methods` runs.
constexpr int kHybridPopulation = 40, kHybridBudget = 2000, kHybridRound = 8;
/// The share of the hybrid's budget its exploration takes by default (NSGA-II finds the basins;
/// the rest refines and fills the front).
constexpr double kHybridExploration = 0.3;

/// The hybrid's default exploration: generations so that population x (generations + 1) is
/// kHybridExploration of the budget (at least 1).
int hybrid_generations(int population, int evaluations) {
  const long long pop = optim::nsga2_population(population);
  return std::max(
      1, static_cast<int>(kHybridExploration * evaluations / static_cast<double>(pop)) - 1);
}

ParetoMethodConfig parse_method(Ctx& ctx, const json* block, const std::string& path) {
  ParetoMethodConfig mc;
  Obj mo(ctx, block, path);
  if (!mo.ok()) return mc;
  const auto name =
      mo.choice("name", true, {"nnc", "epsilon_constraint", "weighted_sum", "nsga2", "hybrid"});
  if (name) mc.name = *name;
  const bool nsga = name && *name == "nsga2";
  const bool hybrid = name && *name == "hybrid";
  const bool pop = nsga || hybrid;
  const std::string points_key = pop ? "population" : "points";
  const auto points = int_key(mo, points_key, nsga ? 40 : hybrid ? kHybridPopulation : 21);
  mo.get(pop ? "points" : "population", false);
  if (mo.has(pop ? "points" : "population"))
    ctx.error(mo.at(pop ? "points" : "population"),
              pop ? mc.name + " takes \"population\", not \"points\""
                  : "\"population\" is for nsga2 and hybrid; this method takes \"points\"");
  const auto spp = int_key(mo, "starts_per_point", 1);
  const auto anchor = mo.has("anchor_starts") ? int_key(mo, "anchor_starts", 0) : std::nullopt;
  if (pop && mo.has("anchor_starts"))
    ctx.error(mo.at("anchor_starts"),
              mc.name +
                  " has no anchor_starts: it is for nnc, epsilon_constraint and "
                  "weighted_sum" +
                  (hybrid ? " (the hybrid's anchors start from its exploration's front, with "
                            "starts_per_point starts)"
                          : ""));
  const auto seed = mo.integer("seed", false, 1, 0, std::numeric_limits<long long>::max());
  const auto evals = int_key(mo, "evaluations", kHybridBudget);
  const auto round = int_key(mo, "round", kHybridRound);
  for (const char* k : {"evaluations", "round"})
    if (!hybrid && mo.has(k)) ctx.error(mo.at(k), "\"" + std::string(k) + "\" is for hybrid only");
  const bool gens_given = mo.has("generations");
  const auto gens = int_key(mo, "generations", 50);
  if (!pop && gens_given)
    ctx.error(mo.at("generations"), "\"generations\" is for nsga2 and hybrid");
  json jal;
  if (hybrid && !mo.has("algorithm")) {
    mo.get("algorithm", false);
    const json def = {{"name", "nlopt:LN_COBYLA"}, {"max_evals", 30}};
    jal = parse_algorithm(ctx, &def, mo.at("algorithm"), mc.algorithm);
  } else if (!nsga) {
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
  if (evals) mc.evaluations = static_cast<int>(*evals);
  if (round) mc.round = static_cast<int>(*round);
  if (gens) mc.generations = static_cast<int>(*gens);
  if (hybrid && !gens_given) mc.generations = hybrid_generations(mc.points, mc.evaluations);
  if (name) {  // the ranges: ParetoOptions::validate(), at this block's keys
    optim::ParetoOptions po;
    po.method = mc.name;
    po.points = mc.points;
    po.starts_per_point = mc.starts_per_point;
    po.anchor_starts = mc.anchor_starts;
    po.generations = mc.generations;
    po.evaluations = mc.evaluations;
    po.round = mc.round;
    // A derived exploration too large for the budget is the population's (or budget's) fault.
    report_issues(
        ctx, mo, po.validate(),
        {{"points", points_key}, {"generations", gens_given ? "generations" : "population"}});
  }
  mc.resolved = {{"name", mc.name}, {"seed", mc.seed}};
  if (nsga) {
    mc.resolved["population"] = mc.points;
    mc.resolved["generations"] = mc.generations;
  } else if (hybrid) {
    mc.resolved["evaluations"] = mc.evaluations;
    mc.resolved["population"] = mc.points;
    mc.resolved["generations"] = mc.generations;
    mc.resolved["round"] = mc.round;
    mc.resolved["starts_per_point"] = mc.starts_per_point;
    mc.resolved["algorithm"] = jal;
  } else {
    mc.resolved["points"] = mc.points;
    mc.resolved["starts_per_point"] = mc.starts_per_point;
    mc.resolved["anchor_starts"] = mc.anchor_starts.value_or(mc.starts_per_point + 3);
    mc.resolved["algorithm"] = jal;
  }
  return mc;
}

/// study.compare_without: a non-empty list of the metrics of the study's constraints, each once.
void parse_compare_without(Ctx& ctx, Obj& study, json& jstudy, ParetoConfig& pc) {
  if (!study.has("compare_without")) {
    study.get("compare_without", false);
    return;
  }
  const json* c = study.get("compare_without", false);
  const std::string at = study.at("compare_without");
  std::string bounded;
  for (const auto& b : pc.constraints)
    if (bounded.find("\"" + b.metric + "\"") == std::string::npos)
      bounded += (bounded.empty() ? "" : ", ") + ("\"" + b.metric + "\"");
  if (!c->is_array() || c->empty()) {
    ctx.error(at,
              "expected a non-empty array of the metrics of /study/constraints whose bounds "
              "a second run drops, got " +
                  show(*c));
    return;
  }
  for (std::size_t k = 0; k < c->size(); ++k) {
    const std::string ak = at + "/" + std::to_string(k);
    const json& e = (*c)[k];
    if (!e.is_string()) {
      ctx.error(ak, "expected a metric name (a string), got " + show(e));
      continue;
    }
    const std::string m = e.get<std::string>();
    const bool constrained = std::any_of(pc.constraints.begin(), pc.constraints.end(),
                                         [&](const optim::Bound& b) { return b.metric == m; });
    if (!constrained) {
      ctx.error(ak, "\"" + m + "\" is not bounded by /study/constraints, so there is nothing to " +
                        "drop: expected one of " +
                        (bounded.empty() ? std::string("its metrics (it has none)") : bounded));
      continue;
    }
    if (std::find(pc.compare_without.begin(), pc.compare_without.end(), m) !=
        pc.compare_without.end()) {
      ctx.error(ak, "\"" + m + "\" is already listed");
      continue;
    }
    pc.compare_without.push_back(m);
  }
  jstudy["compare_without"] = pc.compare_without;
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
  parse_compare_without(ctx, study, jstudy, pc);
  const bool one = study.has("method"), many = study.has("methods");
  if (one && many)
    ctx.error(study.at("method"), "give \"method\" (one) or \"methods\" (a list), not both");
  json jm = json::array();
  if (!one && !many) {  // the default: the hybrid with its defaults
    const json def = {{"name", "hybrid"}};
    pc.methods.push_back(parse_method(ctx, &def, study.at("method")));
    pc.methods.back().path = study.at("method");
    jm.push_back(pc.methods.back().resolved);
  }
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
  if (const auto f = study.string("reference_front", false)) pc.reference_front_file = *f;
  return pc;
}

/// study.reference_front: reads the file (relative to the config's folder) into
/// pc.reference_front, one point per row, the objectives' columns by their metric names.
void load_reference_front(Ctx& ctx, const std::string& base_dir, ParetoConfig& pc, json& jstudy) {
  const std::string key = "/study/reference_front";
  fs::path p(pc.reference_front_file);
  if (p.is_relative()) p = fs::path(base_dir) / p;
  pc.reference_front_file = p.lexically_normal().string();
  if (!input::valid_utf8(pc.reference_front_file)) {
    ctx.error(key, "the reference front's path " + input::printable(pc.reference_front_file) +
                       " is not valid UTF-8 (it is written into the result files)");
    return;
  }
  jstudy["reference_front"] = pc.reference_front_file;
  // The trajectory files' reader: the objectives' columns by their metric names; a comment line
  // "# problem_hash: H" records the problem the front was made for.
  std::vector<std::string> names;
  for (const auto& o : pc.objectives) names.push_back(o.metric);
  try {
    CsvColumns tab = read_csv_columns(pc.reference_front_file, names, 1);
    const std::string tag = "problem_hash:";
    for (const std::string& c : tab.comments)
      if (c.rfind(tag, 0) == 0 && pc.reference_front_hash.empty()) {
        const auto b = c.find_first_not_of(" \t", tag.size());
        pc.reference_front_hash = b == std::string::npos ? "" : c.substr(b);
      }
    for (std::size_t r = 0; r < tab.lines.size(); ++r) {
      std::vector<double> pt;
      for (const auto& col : tab.cols) pt.push_back(col[r]);
      pc.reference_front.push_back(std::move(pt));
    }
  } catch (const CsvError& e) {
    ctx.error(key, std::string("the reference front ") + e.what());
  }
}

void check_pareto(Ctx& ctx, const StudyConfig& cfg) {
  const ParetoConfig& pc = *cfg.pareto;
  std::vector<std::pair<std::string, std::string>> objectives;
  for (std::size_t i = 0; i < pc.objectives.size(); ++i)
    objectives.push_back(
        {pc.objectives[i].metric, "/study/objectives/" + std::to_string(i) + "/metric"});
  check_problem(ctx, cfg, pc.variables, pc.constraints, objectives);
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

/// The config's name for the study: study.name, by default the config file's stem made safe.
std::string default_study_name(const std::string& config_path) {
  std::string stem = fs::path(config_path).stem().string();
  for (char& c : stem)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') c = '_';
  if (stem.empty() || stem.find_first_not_of('.') == std::string::npos) stem = "study";
  return stem;
}

/// study.vary (sweep studies): one or two design keys, each {"from", "to", "steps"}.
void parse_sweep(Ctx& ctx, Obj& study, StudyConfig& cfg, json& jstudy) {
  const json* vary = study.get("vary", true);
  const std::string vpath = study.at("vary");
  if (vary && (!vary->is_object() || vary->empty() || vary->size() > 2)) {
    ctx.error(
        vpath,
        "expected an object of one or two design keys, each {\"from\", \"to\", \"steps\"}, got " +
            show(*vary));
    return;
  }
  if (!vary) return;
  json jvary = json::object();
  for (auto it = vary->begin(); it != vary->end(); ++it) {
    const std::string kpath = vpath + "/" + it.key();
    const DesignKey* dk = design_key_or_error(ctx, it.key(), kpath);
    if (!dk) continue;
    Obj ax(ctx, &it.value(), kpath);
    if (!ax.ok()) continue;
    const auto from =
        ax.number("from", true, std::nullopt, dk->lo, dk->hi, dk->open_lo, dk->open_hi, dk->unit);
    const auto to =
        ax.number("to", true, std::nullopt, dk->lo, dk->hi, dk->open_lo, dk->open_hi, dk->unit);
    const auto steps = ax.integer("steps", true, std::nullopt, 1, 100000);
    ax.finish();
    if (!from || !to || !steps) continue;
    if (*steps > 1 && !(*to > *from))
      ctx.error(kpath + "/to",
                num(*to) + " must be greater than from = " + num(*from) + " when steps > 1");
    cfg.sweep.push_back(SweepAxis{it.key(), *from, *to, static_cast<int>(*steps)});
    jvary[it.key()] = {{"from", *from}, {"to", *to}, {"steps", *steps}};
  }
  jstudy["vary"] = jvary;
}

/// The study block: kind, name, threads and the kind's own keys. Returns it as resolved.
json parse_study(Ctx& ctx, Obj& root, StudyConfig& cfg) {
  Obj study(ctx, root.get("study", true), "/study");
  const auto kind = study.choice("kind", true, {"evaluate", "sweep", "optimize", "pareto"});
  const auto name = study.string("name", false, default_study_name(cfg.config_path));
  if (name &&
      (name->size() > 100 || !std::regex_match(*name, std::regex("[A-Za-z0-9_.-]{1,100}")) ||
       name->find_first_not_of('.') == std::string::npos))
    ctx.error(study.at("name"),
              "\"" + input::truncated(*name) +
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
  if (kind && *kind == "sweep") parse_sweep(ctx, study, cfg, jstudy);
  if (kind && *kind == "optimize") cfg.optimize = parse_optimize(ctx, study, jstudy);
  if (kind && *kind == "pareto") cfg.pareto = parse_pareto(ctx, study, jstudy);
  study.finish();
  return jstudy;
}

/// The design block and gravity_m_per_s2 (into cfg.design and `resolved`).
void parse_design_and_gravity(Ctx& ctx, Obj& root, StudyConfig& cfg, json& resolved) {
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
}

/// The evaluation block: the JSON's types here; the ranges are EvalOptions::validate()'s,
/// mapped to the block's keys. Returns it as resolved.
json parse_evaluation(Ctx& ctx, Obj& root, EvalOptions& eval) {
  Obj ev(ctx, root.get("evaluation", false), "/evaluation");
  if (ev.ok()) {
    const auto st = ev.finite("serial_tol", false, eval.serial_tol, "");
    const auto pt = ev.finite("parallel_tol", false, eval.parallel_tol, "");
    const auto sp = ev.finite("split_sin_phi_tol", false, eval.split_sin_phi_tol, "");
    const auto bj = ev.finite("branch_jump_tol", false, eval.branch_jump_tol_rad, "rad");
    ev.finish();
    if (st) eval.serial_tol = *st;
    if (pt) eval.parallel_tol = *pt;
    if (sp) eval.split_sin_phi_tol = *sp;
    if (bj) eval.branch_jump_tol_rad = *bj;
    report_issues(ctx, ev, eval.validate(), {{"branch_jump_tol_rad", "branch_jump_tol"}});
  }
  return {{"serial_tol", eval.serial_tol},
          {"parallel_tol", eval.parallel_tol},
          {"split_sin_phi_tol", eval.split_sin_phi_tol},
          {"branch_jump_tol", eval.branch_jump_tol_rad}};
}

/// The workspace block's keys of WorkspaceRegion's fields.
const std::vector<FieldKey> kWorkspaceKeys = {{"tilt_max", "tilt_max_deg", kDeg, "deg"},
                                              {"torsion_lo", "torsion_deg/0", kDeg, "deg"},
                                              {"torsion_hi", "torsion_deg/1", kDeg, "deg"},
                                              {"samples", "samples"}};

/// The workspace block (optional): each field checked by WorkspaceRegion::validate as it is
/// read (samples against its limits as an integer), in degrees.
void parse_workspace(Ctx& ctx, Obj& root, StudyConfig& cfg, json& resolved) {
  if (!root.has("workspace")) return;
  Obj ws(ctx, root.get("workspace", false), "/workspace");
  if (!ws.ok()) return;
  WorkspaceRegion r;
  auto tilt = ws.finite("tilt_max_deg", true, std::nullopt, "deg");
  if (tilt) {
    r.tilt_max = *tilt * kDeg;
    if (report_issues(ctx, ws, issues_of(r.validate(), "tilt_max"), kWorkspaceKeys)) tilt.reset();
  }
  const auto tor = number_array<2>(ctx, ws.get("torsion_deg", false), ws.at("torsion_deg"), "deg");
  const auto n = ws.integer("samples", false, 1000, WorkspaceRegion::kMinSamples,
                            WorkspaceRegion::kMaxSamples);
  ws.finish();
  if (tor) {
    r.torsion_lo = (*tor)[0] * kDeg;
    r.torsion_hi = (*tor)[1] * kDeg;
    // In degrees as written: the only torsion issue a finite pair can have is lo > hi.
    for (const FieldIssue& i : r.validate())
      if (i.field == "torsion_lo" || i.field == "torsion_hi")
        ctx.error(ws.at("torsion_deg"),
                  "[" + num((*tor)[0]) + ", " + num((*tor)[1]) + "] must have lo <= hi");
  }
  if (!tilt || !n) return;
  r.samples = static_cast<std::size_t>(*n);
  cfg.workspace = r;
  resolved["workspace"] = {{"tilt_max_deg", *tilt},
                           {"torsion_deg", tor ? json{(*tor)[0], (*tor)[1]} : json{0.0, 0.0}},
                           {"samples", *n}};
}

/// Whether the study is the paper's: its geometry (alpha1, alpha2, beta, gamma) on its harmonic
/// trajectory.
bool is_paper_study(const StudyConfig& cfg) {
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
  return paper_geometry && paper_trajectory;
}

/// The report block (optional): paper_findings, by default on for the paper's study;
/// clearance_width_deg, the link width a Pareto report checks the front's clearance against.
void parse_report(Ctx& ctx, Obj& root, StudyConfig& cfg, json& resolved) {
  cfg.paper_findings = is_paper_study(cfg);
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
      if (const auto w = rep.number("clearance_width_deg", false, cfg.clearance_width_deg, 0, 90,
                                    false, false, "deg"))
        cfg.clearance_width_deg = *w;
      rep.finish();
    }
  }
  resolved["report"] = {{"paper_findings", cfg.paper_findings},
                        {"clearance_width_deg", cfg.clearance_width_deg}};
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

void set_design_block_key(json& design, const std::string& key, double value) {
  if (key == "payload_mass_kg")
    design["payload"]["mass_kg"] = value;
  else if (key == "actuator_inertia_kg_m2")
    design["actuator_inertia_kg_m2"] = {value, value, value};
  else
    design[key] = value;
}

json design_to_json(const DesignParams& p) {
  json d = json::object();
  for (const auto& k : design_keys())
    if (design_block_scalar(k.key)) d[k.key] = get_design_key(p, k.key);
  d["working_mode"] = {p.mode[0], p.mode[1], p.mode[2]};
  d["theta_reference_deg"] = {p.theta_reference[0] / kDeg, p.theta_reference[1] / kDeg,
                              p.theta_reference[2] / kDeg};
  carried_to_json(p, d);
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
  resolved["study"] = parse_study(ctx, root, cfg);
  if (cfg.pareto && !cfg.pareto->reference_front_file.empty())
    load_reference_front(ctx, base_dir, *cfg.pareto, resolved["study"]);
  parse_design_and_gravity(ctx, root, cfg, resolved);
  Obj tr(ctx, root.get("trajectory", true), "/trajectory");
  json jtr;
  if (tr.ok()) parse_trajectory(ctx, tr, base_dir, cfg.trajectory, jtr);
  resolved["trajectory"] = jtr;
  resolved["evaluation"] = parse_evaluation(ctx, root, cfg.eval);
  parse_workspace(ctx, root, cfg, resolved);
  parse_report(ctx, root, cfg, resolved);
  if (cfg.optimize) check_optimize(ctx, cfg);
  if (cfg.pareto) check_pareto(ctx, cfg);
  root.get("$schema", false);  // tolerated, ignored
  if (const json* c = root.get("comment", false); c && !c->is_string())
    ctx.error("/comment", "expected a string (free text), got " + type_name(*c));
  root.finish();

  // The design's numbers were each checked by spm::validate as they were read; the model's own
  // check is the backstop (the derived masses and inertias must be finite too).
  if (ctx.issues.empty()) try {
      const Model m(cfg.design);
    } catch (const DesignError& e) {
      for (const auto& msg : e.errors()) ctx.error("/design", msg);
    }
  if (!ctx.issues.empty()) throw ConfigError(config_path, ctx.issues);
  plausibility(ctx, doc, "");
  cfg.resolved = resolved;
  cfg.warnings = std::move(ctx.warnings);
  return cfg;
}

StudyConfig parse_config_text(const std::string& text, const std::string& config_path,
                              const std::string& base_dir) {
  return parse_config(json_reader::parse_document(text, config_path), config_path, base_dir);
}

json warnings_json(const StudyConfig& cfg) {
  json a = json::array();
  for (const auto& w : cfg.warnings) a.push_back({{"path", w.path}, {"message", w.message}});
  return a;
}

StudyConfig load_config(const std::string& path) {
  // The path goes into the result files' JSON (as an absolute path: the working folder's name
  // counts too), which must be UTF-8: refused here, before any work.
  std::error_code ec;
  const fs::path abs = fs::absolute(fs::path(path), ec);
  if (!input::valid_utf8(path) || (!ec && !input::valid_utf8(abs.string())))
    throw ConfigError(path, {{"", "the config path " + input::printable(ec ? path : abs.string()) +
                                      " is not valid UTF-8 (its name is written into the "
                                      "result files): rename the file or folder"}});
  const input::RegularFile file(path, input::kMaxConfigBytes, "the config file");
  if (!file.ok()) throw ConfigError(path, {{"", file.error()}});
  std::string text;
  if (!file.read_up_to(text, input::kMaxConfigBytes + 1))
    throw ConfigError(path,
                      {{"", std::string("cannot read the config file: ") + std::strerror(errno)}});
  if (text.size() > input::kMaxConfigBytes)  // it grew since it was opened
    throw ConfigError(path, {{"", "the config file is larger than the limit of " +
                                      input::size_text(input::kMaxConfigBytes)}});
  return parse_config_text(text, path, abs.parent_path().string());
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
