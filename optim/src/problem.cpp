#include "spm/optim/problem.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "spm/optim/design_space.hpp"

namespace spm::optim {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double v) { return format_number(v, 12); }
}  // namespace

const std::vector<const MetricDef*>& optimizable_metrics() {
  static const std::vector<const MetricDef*> m = [] {
    std::vector<const MetricDef*> v;
    for (const MetricDef& d : metric_table())
      if (d.optimizable()) v.push_back(&d);
    return v;
  }();
  return m;
}

const MetricDef* find_optimizable(const std::string& name) {
  const MetricDef* d = find_metric(name);
  return d && d->optimizable() ? d : nullptr;
}

std::vector<FieldIssue> ProblemSpec::validate() const {
  std::vector<FieldIssue> e;
  if (variables.empty()) e.push_back({"variables", "at least one design key must be free"});
  for (std::size_t j = 0; j < variables.size(); ++j) {
    const Variable& v = variables[j];
    const std::string at = "variables/" + v.key;
    const DesignKey* k = find_design_key(v.key);
    if (!k) {
      e.push_back({at, "not a numeric design key"});
      continue;
    }
    for (std::size_t i = 0; i < j; ++i)
      if (variables[i].key == v.key) e.push_back({at, "appears twice"});
    const std::string range = "[" + num(v.lo) + ", " + num(v.hi) + "]";
    if (!(std::isfinite(v.lo) && std::isfinite(v.hi))) {
      e.push_back({at, range + " must be finite"});
    } else if (!(v.hi > v.lo)) {
      e.push_back({at, range + " is " + (v.hi == v.lo ? "empty" : "inverted") +
                           ": expected [lo, hi] with lo < hi"});
    } else if ((k->open_lo ? !(v.lo > k->lo) : !(v.lo >= k->lo)) ||
               (k->open_hi ? !(v.hi < k->hi) : !(v.hi <= k->hi))) {
      e.push_back({at, range + " leaves the key's range " + (k->open_lo ? "(" : "[") + num(k->lo) +
                           ", " + num(k->hi) + (k->open_hi || std::isinf(k->hi) ? ")" : "]") + " " +
                           k->unit});
    } else {
      // In config units through the SI design: 15 deg reads back as 14.999999999999998.
      const double x0 = get_design_key(base, v.key);
      const double slack = 1e-12 * std::max({1.0, std::abs(v.lo), std::abs(v.hi)});
      if (!(x0 >= v.lo - slack && x0 <= v.hi + slack))
        e.push_back({at, "the start " + num(x0) + " (base/" + v.key + ") is outside " + range});
    }
  }
  if (variables.size() > static_cast<std::size_t>(kMaxDesignDirections))
    e.push_back({"variables",
                 "at most " + std::to_string(kMaxDesignDirections) + " design keys can be free"});
  auto check_metric = [&](const std::string& at, const std::string& name) {
    const MetricDef* mi = find_optimizable(name);
    if (!mi) e.push_back({at, "unknown metric \"" + name + "\""});
    if (mi && mi->needs_workspace && !orientations) e.push_back({at, name + " needs orientations"});
  };
  check_metric("objective/metric", objective);
  for (std::size_t c = 0; c < constraints.size(); ++c) {
    const Bound& b = constraints[c];
    const std::string at = "constraints/" + std::to_string(c);
    check_metric(at + "/metric", b.metric);
    if (!b.min && !b.max) e.push_back({at, "needs \"min\", \"max\" or both"});
    if (b.min && b.max && !(*b.max >= *b.min))
      e.push_back({at, "min " + num(*b.min) + " is above max " + num(*b.max)});
  }
  if (!(constraint_tol >= 0 && constraint_tol <= 1))
    e.push_back(
        {"constraint_tol", out_of_range_message(num(constraint_tol), {0, 1}), ValueRange{0, 1}});
  if (!samples || samples->empty()) e.push_back({"samples", "the trajectory has no samples"});
  return e;
}

std::vector<double> ProblemSpec::start() const {
  std::vector<double> x;
  for (const auto& v : variables) x.push_back(get_design_key(base, v.key));
  return x;
}

PointEval model_point(const ProblemSpec& spec, const std::vector<double>& x, TimeSeries* series,
                      const RunContext* ctx) {
  const auto t0 = std::chrono::steady_clock::now();
  PointEval p;
  p.x = x;
  DesignParams d = spec.base;
  for (std::size_t j = 0; j < x.size(); ++j) set_design_key(d, spec.variables[j].key, x[j]);
  try {
    if (ctx && ctx->before_evaluation) ctx->before_evaluation(x);
    const Model model(d);
    Data data(model);
    const Evaluation ev = evaluate_trajectory(model, data, *spec.samples, spec.eval, series);
    p.metrics = ev.metrics;
    p.infeasibility = ev.infeasibility;
    p.design_feasible = ev.feasible;
    if (spec.orientations) p.workspace = workspace_gci(model, data, *spec.orientations, spec.eval);
  } catch (const DesignError&) {
    p.infeasibility = {Reason::NonFiniteInput, 0.0, -1};
  } catch (const Interrupted&) {
    throw;
  } catch (const std::exception& e) {
    p = PointEval{};
    p.x = x;
    p.fault = std::string("exception: ") + e.what();
  }
  p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return p;
}

void finish_point(const ProblemSpec& spec, PointEval& p) {
  p.objective = kNaN;
  p.constraints.assign(spec.constraints.size(), kNaN);
  p.lin_values.clear();
  p.linear.clear();
  p.violation = 0;
  p.bound_violation = 0;
  p.feasible = false;
  if (p.fault.rfind("non_finite_metric", 0) == 0) p.fault.clear();  // decided again below
  if (!p.design_feasible) {
    p.violation = kInf;
    return;
  }
  p.objective = metric_value(spec.objective, p.metrics, p.workspace);
  // The first metric the problem needs that is not finite, if any.
  std::string nonfinite = spec.lin_objective || std::isfinite(p.objective) ? "" : spec.objective;
  double viol = 0;
  if (!spec.lin_metrics.empty()) {
    for (const auto& m : spec.lin_metrics) {
      p.lin_values.push_back(metric_value(m, p.metrics, p.workspace));
      if (!std::isfinite(p.lin_values.back()) && nonfinite.empty()) nonfinite = m;
    }
    if (spec.lin_objective) p.objective = (*spec.lin_objective)(p.lin_values);
    for (const auto& form : spec.lin_constraints) {
      const double v = form(p.lin_values);
      p.linear.push_back(v);
      viol = std::max(viol, std::isfinite(v) ? v : kInf);
    }
  }
  // The bounds' relative violation alone, then with the scalarization's linear forms.
  double bviol = 0;
  for (std::size_t c = 0; c < spec.constraints.size(); ++c) {
    const Bound& b = spec.constraints[c];
    const double v = metric_value(b.metric, p.metrics, p.workspace);
    p.constraints[c] = v;
    if (!std::isfinite(v)) {
      bviol = kInf;
      if (nonfinite.empty()) nonfinite = b.metric;
      continue;
    }
    if (b.min) bviol = std::max(bviol, (*b.min - v) / bound_scale(*b.min));
    if (b.max) bviol = std::max(bviol, (v - *b.max) / bound_scale(*b.max));
  }
  p.violation = std::max({0.0, viol, bviol});
  p.feasible = std::isfinite(p.objective) && p.violation <= spec.constraint_tol;
  p.bound_violation = std::max(0.0, bviol);
  if (!nonfinite.empty() && p.fault.empty())
    p.fault = "non_finite_metric: " + nonfinite + " is not finite at this design";
}

PointEval evaluate_point(const ProblemSpec& spec, const std::vector<double>& x, TimeSeries* series,
                         const RunContext* ctx) {
  PointEval p = model_point(spec, x, series, ctx);
  finish_point(spec, p);
  return p;
}

PointEval evaluate_recorded(const ProblemSpec& spec, const RunContext& ctx,
                            const std::vector<double>& x, TimeSeries* series,
                            const std::string& task, std::size_t seq, bool* series_filled) {
  if (series_filled) *series_filled = series != nullptr;
  if (ctx.stop_requested()) throw Interrupted();
  PointEval p;
  if (ctx.journal && ctx.journal->find(x, p)) {
    if (series_filled) *series_filled = false;
  } else {
    p = model_point(spec, x, series, &ctx);
  }
  finish_point(spec, p);
  if (ctx.journal) ctx.journal->record(task, seq, p);
  return p;
}

std::string failure_reason(const PointEval& p) {
  if (!p.fault.empty()) return p.fault.substr(0, p.fault.find(':'));
  if (!p.design_feasible) return to_string(p.infeasibility.reason);
  return "";
}

const char* to_string(Formulation f) { return f == Formulation::Direct ? "direct" : "epigraph"; }

std::optional<std::string> choose_formulation(const ProblemSpec& spec, const AlgorithmInfo& a,
                                              Formulation& out) {
  if (!a.gradient) {
    out = Formulation::Direct;
    return std::nullopt;
  }
  out = Formulation::Epigraph;
  for (std::size_t k = 0; k < spec.lin_metrics.size(); ++k) {
    const MetricDef* mi = find_optimizable(spec.lin_metrics[k]);
    if (!mi || mi->kind == MetricKind::Sum) continue;
    // An epigraph variable stands for a maximum only where more is worse (coefficients >= 0),
    // for a minimum only where more is better (<= 0).
    auto ok = [&](const LinearForm& f) {
      return mi->kind == MetricKind::Max ? f.coef[k] >= 0 : f.coef[k] <= 0;
    };
    bool fine = !spec.lin_objective || ok(*spec.lin_objective);
    for (const auto& f : spec.lin_constraints) fine = fine && ok(f);
    if (!fine)
      return "the scalarization weighs " + spec.lin_metrics[k] + " (a " +
             (mi->kind == MetricKind::Max ? "maximum" : "minimum") +
             " over the samples) with the sign that has no epigraph form: not smooth, so the "
             "gradient-based " +
             a.name + " cannot take it";
  }
  const MetricDef* obj = spec.lin_objective ? nullptr : find_optimizable(spec.objective);
  if (obj && ((obj->kind == MetricKind::Max && spec.maximize) ||
              (obj->kind == MetricKind::Min && !spec.maximize)))
    return "objective " + spec.objective + " is a " +
           (obj->kind == MetricKind::Max ? "maximum" : "minimum") + " over the samples; " +
           (spec.maximize ? "maximizing" : "minimizing") +
           " it is not smooth and has no "
           "epigraph form, so the gradient-based " +
           a.name + " cannot take it: use a derivative-free algorithm";
  for (std::size_t c = 0; c < spec.constraints.size(); ++c) {
    const Bound& b = spec.constraints[c];
    const MetricDef* mi = find_optimizable(b.metric);
    if (!mi) continue;
    if ((mi->kind == MetricKind::Max && b.min) || (mi->kind == MetricKind::Min && b.max))
      return "constraint " + std::to_string(c) + " (" + b.metric + (b.min ? " >= " : " <= ") +
             "...) bounds a " + (mi->kind == MetricKind::Max ? "maximum" : "minimum") +
             " over the samples from the wrong side: not smooth, no epigraph form, so the "
             "gradient-based " +
             a.name + " cannot take it: use a derivative-free algorithm";
  }
  return std::nullopt;
}

}  // namespace spm::optim
