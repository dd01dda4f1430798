// DesignProblem: the design problem as the NLP a solver sees (optim/problem.hpp's second
// half): scaling to [0, 1]^n, epigraph rows, exact gradients, replay of a resumed solve.
#include <algorithm>
#include <cmath>
#include <limits>

#include "spm/gradient.hpp"
#include "spm/optim/design_space.hpp"
#include "spm/optim/parallel.hpp"
#include "spm/optim/problem.hpp"

namespace spm::optim {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTMax = 1e6;  // bound of the epigraph variable (scaled units)

std::string num(double v) { return format_number(v, 12); }

/// Runs f(k) for k < n in parallel, isolated so that a waiting thread never picks up another
/// solve's task (which would change that thread's NLopt random state).
struct ParallelForEach {
  template <class F>
  void operator()(std::size_t n, F&& f) const {
    par::for_each(n, f, 16, /*isolate=*/true);
  }
};
}  // namespace

DesignProblem::DesignProblem(const ProblemSpec& spec, Formulation form, double f_scale,
                             const std::vector<double>& lin_scales)
    : spec_(spec), form_(form), obj_(find_optimizable(spec.objective)) {
  lin_ = spec.lin_objective.has_value();
  epigraph_t_ = !lin_ && form_ == Formulation::Epigraph && obj_->kind != MetricKind::Sum;
  f_scale_ = !lin_ && std::isfinite(f_scale) && f_scale > 0 ? f_scale : 1.0;
  n_ = static_cast<int>(spec.variables.size()) + (epigraph_t_ ? 1 : 0);
  for (std::size_t k = 0; k < spec.lin_metrics.size(); ++k) {
    const MetricDef* mi = find_optimizable(spec.lin_metrics[k]);
    const bool t = form_ == Formulation::Epigraph && mi && mi->kind != MetricKind::Sum;
    lin_tvar_.push_back(t ? n_++ : -1);
    const double sc = k < lin_scales.size() ? std::abs(lin_scales[k]) : 1.0;
    lin_scale_.push_back(std::isfinite(sc) && sc > 0 ? sc : 1.0);
  }
  build_rows();
}

void DesignProblem::build_rows() {
  const std::size_t ns = spec_.samples->size();
  // One row per sample (and joint or leg) of the metric's quantity.
  int families = 0;
  auto per_sample_rows = [&](const std::string& metric, int side, double scale, int tvar) {
    const SampleQuantity q = find_optimizable(metric)->sample;
    for (std::size_t k = 0; k < ns; ++k)
      for (int i = 0; i < per_sample(q); ++i) {
        rows_.push_back(Row{Row::Sample, -1, side, k, i, scale, tvar, q});
        rows_.back().family = families + i;
      }
    families += per_sample(q);
  };
  for (std::size_t c = 0; c < spec_.constraints.size(); ++c) {
    const Bound& b = spec_.constraints[c];
    const MetricDef* mi = find_optimizable(b.metric);
    const bool samplewise = form_ == Formulation::Epigraph && mi->kind != MetricKind::Sum;
    for (int side : {-1, +1}) {
      const std::optional<double>& B = side < 0 ? b.min : b.max;
      if (!B) continue;
      if (samplewise)
        per_sample_rows(b.metric, side, *B, -1);
      else
        rows_.push_back(Row{Row::Metric, static_cast<int>(c), side, 0, 0, bound_scale(*B), -1});
    }
  }
  if (epigraph_t_)
    per_sample_rows(spec_.objective, spec_.maximize ? -1 : +1, f_scale_,
                    static_cast<int>(spec_.variables.size()));
  for (std::size_t c = 0; c < spec_.lin_constraints.size(); ++c)
    rows_.push_back(Row{Row::Linear, static_cast<int>(c), +1, 0, 0, 1.0, -1});
  for (std::size_t m = 0; m < lin_tvar_.size(); ++m) {
    if (lin_tvar_[m] < 0) continue;
    const bool is_max = find_optimizable(spec_.lin_metrics[m])->kind == MetricKind::Max;
    per_sample_rows(spec_.lin_metrics[m], is_max ? +1 : -1, lin_scale_[m], lin_tvar_[m]);
  }
}

void DesignProblem::bounds(double* lo, double* hi) const {
  const std::size_t nv = spec_.variables.size();
  for (std::size_t j = 0; j < nv; ++j) {
    lo[j] = 0;
    hi[j] = 1;
  }
  for (std::size_t j = nv; j < static_cast<std::size_t>(n_); ++j) {  // epigraph variables
    lo[j] = 0;
    hi[j] = kTMax;
  }
}

void DesignProblem::constraint_bounds(double* g_lo, double* g_hi) const {
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    g_lo[r] = -kInf;
    g_hi[r] = 0;
  }
}

bool DesignProblem::depends(int r, int j) const {
  const Row& w = rows_[static_cast<std::size_t>(r)];
  const int nv = static_cast<int>(spec_.variables.size());
  if (w.kind != Row::Linear) return j < nv || j == w.tvar;
  // A scalarization row: sum_m coef[m] * (the metric, or lin_scale * its epigraph variable).
  const LinearForm& form = spec_.lin_constraints[static_cast<std::size_t>(w.bound)];
  for (std::size_t m = 0; m < lin_tvar_.size(); ++m) {
    if (form.coef[m] == 0) continue;
    if (lin_tvar_[m] >= 0 ? j == lin_tvar_[m] : j < nv) return true;
  }
  return false;
}

int DesignProblem::row_family(int r, std::size_t& index) const {
  const Row& w = rows_[static_cast<std::size_t>(r)];
  index = w.sample;
  return w.kind == Row::Sample ? w.family : -1;
}

std::vector<double> DesignProblem::x_of(const double* z) const {
  std::vector<double> x(spec_.variables.size());
  for (std::size_t j = 0; j < x.size(); ++j) {
    const Variable& v = spec_.variables[j];
    x[j] = v.lo + std::min(std::max(z[j], 0.0), 1.0) * (v.hi - v.lo);
  }
  return x;
}

std::vector<double> DesignProblem::z_of(const std::vector<double>& x, const PointEval& p) const {
  std::vector<double> z(static_cast<std::size_t>(n()));
  for (std::size_t j = 0; j < x.size(); ++j) {
    const Variable& v = spec_.variables[j];
    z[j] = (x[j] - v.lo) / (v.hi - v.lo);
  }
  if (epigraph_t_) {
    const double t = p.design_feasible && std::isfinite(p.objective) ? p.objective / f_scale_ : 1.0;
    z[x.size()] = std::min(kTMax, std::max(0.0, spec_.maximize ? t * (1 - 1e-3) : t * (1 + 1e-3)));
  }
  for (std::size_t m = 0; m < lin_tvar_.size(); ++m) {
    if (lin_tvar_[m] < 0) continue;
    const bool is_max = find_optimizable(spec_.lin_metrics[m])->kind == MetricKind::Max;
    const double v = p.design_feasible && m < p.lin_values.size() ? p.lin_values[m] : kNaN;
    const double t = std::isfinite(v) ? v / lin_scale_[m] : 1.0;
    z[static_cast<std::size_t>(lin_tvar_[m])] =
        std::min(kTMax, std::max(0.0, is_max ? t * (1 + 1e-3) : t * (1 - 1e-3)));
  }
  return z;
}

PointEval DesignProblem::evaluate_start(const std::vector<double>& x, std::vector<double>& z) {
  // Normalize first and evaluate at x_of(z): the cached point is exactly the one any later call
  // at z maps to (x and x_of(z_of(x)) may differ in the last bit).
  std::vector<double> zd(x.size());
  for (std::size_t j = 0; j < x.size(); ++j)
    zd[j] = (x[j] - spec_.variables[j].lo) / (spec_.variables[j].hi - spec_.variables[j].lo);
  const std::vector<double> xs = x_of(zd.data());
  last_ = evaluate_recorded(spec_, run, xs, form_ == Formulation::Epigraph ? &series_ : nullptr,
                            task, history.size(), &series_fresh_);
  z = z_of(xs, last_);
  for (std::size_t j = 0; j < x.size(); ++j) z[j] = zd[j];
  has_last_ = true;
  history.push_back(last_);
  if (on_eval) on_eval(last_);
  return last_;
}

double DesignProblem::scaled_objective(const PointEval& p) const {
  return (spec_.maximize ? -p.objective : p.objective) / f_scale_;
}

bool DesignProblem::eval(const double* z, double& f, double* g) { return values(z, f, g, true); }

bool DesignProblem::values(const double* z, double& f, double* g, bool keep) {
  // The model depends on the design variables only (not on the epigraph t): cache on x, so
  // that a solver moving t alone, or re-asking a point whose z differs only in rounding, costs
  // no new evaluation.
  const std::vector<double> x = x_of(z);
  const bool epigraph = form_ == Formulation::Epigraph;
  Journal* journal = run.journal;
  // A resumed gradient-based task: what this point gave the solver before, if kept.
  std::vector<double> kept;
  const bool replayed = epigraph && journal && journal->replay(task, "values", z, n_, kept) &&
                        kept.size() == 2 + rows_.size();
  if (!has_last_ || x != last_.x) {
    if (history.size() >= max_evaluations) {  // the hard cap: no model evaluation beyond it
      capped_ = true;
      return false;
    }
    last_ = evaluate_recorded(spec_, run, x, epigraph && !replayed ? &series_ : nullptr, task,
                              history.size(), &series_fresh_);
    has_last_ = true;
    history.push_back(last_);
    if (on_eval) on_eval(last_);
  }
  // A metric the problem needs is NaN or infinite at a design that follows the trajectory: a
  // fault (recorded so by finish_point), never a number or a penalty handed to the solver.
  if (last_.design_feasible && last_.fault.rfind("non_finite_metric", 0) == 0)
    throw NonFiniteError(last_.fault + " (evaluation " + std::to_string(history.size()) + ")");
  if (replayed) {
    f = kept[1];
    for (std::size_t r = 0; r < rows_.size(); ++r) g[r] = kept[2 + r];
    return kept[0] != 0;
  }
  if (epigraph && last_.design_feasible && !series_fresh_) {
    model_point(spec_, x, &series_, &run);  // a stored evaluation: the rows need its samples
    series_fresh_ = true;
  }
  const bool ok = rows(z, f, g);
  if (!ok && last_.design_feasible && std::isfinite(last_.objective)) {
    // rows() refused a finite design: name the value that is not finite.
    if (!std::isfinite(f)) fault_last("non_finite_objective: the scaled objective is " + num(f));
    for (std::size_t r = 0; r < rows_.size(); ++r)
      if (!std::isfinite(g[r]))
        fault_last("non_finite_constraint: " + row_name(r) + " is " + num(g[r]));
  }
  if (keep && epigraph && journal) {
    kept.assign(2 + rows_.size(), 0.0);
    kept[0] = ok ? 1 : 0;
    if (ok) {
      kept[1] = f;
      for (std::size_t r = 0; r < rows_.size(); ++r) kept[2 + r] = g[r];
    }
    journal->keep(task, "values", z, n_, kept);
  }
  return ok;
}

bool DesignProblem::rows(const double* z, double& f, double* g) {
  const PointEval& p = last_;
  f = 0;
  for (std::size_t r = 0; r < rows_.size(); ++r) g[r] = 0;
  if (!p.design_feasible || !std::isfinite(p.objective)) return false;
  // Scalarization values: an epigraph variable stands in for its metric.
  std::vector<double> lv(lin_tvar_.size());
  for (std::size_t m = 0; m < lv.size(); ++m)
    lv[m] = lin_tvar_[m] >= 0 ? lin_scale_[m] * z[lin_tvar_[m]] : p.lin_values[m];
  if (lin_) {
    f = (*spec_.lin_objective)(lv);
  } else if (epigraph_t_) {
    const double t = z[spec_.variables.size()];
    f = spec_.maximize ? -t : t;
  } else {
    f = scaled_objective(p);
  }
  if (!std::isfinite(f)) return false;
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    const Row& w = rows_[r];
    const bool epi = w.tvar >= 0;
    const double t = epi ? z[w.tvar] : 0.0;
    double v = 0;
    switch (w.kind) {
      case Row::Metric: {
        const double m = p.constraints[static_cast<std::size_t>(w.bound)];
        const Bound& b = spec_.constraints[static_cast<std::size_t>(w.bound)];
        v = w.side < 0 ? (*b.min - m) / w.scale : (m - *b.max) / w.scale;
        break;
      }
      case Row::Linear:
        v = spec_.lin_constraints[static_cast<std::size_t>(w.bound)](lv);
        break;
      case Row::Sample: {
        const double q = sample_value(w.q, series_, w.sample, w.leg);
        if (of_absolute_value(w.q)) {  // (q / s)^2 <= t^2 (or <= 1 for a bound)
          const double a = q / w.scale;
          v = epi ? a * a - t * t : a * a - 1;
        } else if (w.side > 0) {  // a maximum: q / s <= t
          const double a = q / w.scale;
          v = epi ? a - t : a - 1;
        } else {  // a minimum: q / s >= t (q >= B for a bound B <= 0)
          v = epi ? t - q / w.scale : (w.scale > 0 ? 1 - q / w.scale : w.scale - q);
        }
        break;
      }
    }
    g[r] = v;
    if (!std::isfinite(v)) return false;
  }
  return true;
}

std::string DesignProblem::row_name(std::size_t r) const {
  const Row& w = rows_[r];
  auto at = [&](const char* what, bool legs) {
    std::string s = std::string(what) + " at t = " + num((*spec_.samples)[w.sample].t) + " s";
    if (legs) s += std::string(", ") + part_name(w.q) + " " + std::to_string(w.leg + 1);
    return s;
  };
  switch (w.kind) {
    case Row::Metric:
      return "constraint " + std::to_string(w.bound) + " (" +
             spec_.constraints[static_cast<std::size_t>(w.bound)].metric + ")";
    case Row::Linear:
      return "scalarization row " + std::to_string(w.bound);
    case Row::Sample:
      return at(spm::row_name(w.q), per_sample(w.q) == 3);
  }
  return "row " + std::to_string(r);
}

void DesignProblem::fault_last(const std::string& why) {
  if (last_.fault.empty()) last_.fault = why;
  // The point is the last one evaluated: history's last entry, evaluation history.size() - 1.
  if (!history.empty() && history.back().x == last_.x) {
    history.back().fault = last_.fault;
    if (run.journal) run.journal->record(task, history.size() - 1, history.back());
  }
  throw NonFiniteError(why + " (evaluation " + std::to_string(history.size()) + ")");
}

bool DesignProblem::gradient(const double* z, double* grad_f, double* jac) {
  Journal* journal = run.journal;
  if (run.stop_requested()) throw Interrupted();
  const std::size_t nz = static_cast<std::size_t>(n()), m = rows_.size();
  std::vector<double> kept;
  if (journal && journal->replay(task, "gradient", z, n_, kept) && kept.size() == 1 + nz + m * nz) {
    for (std::size_t j = 0; j < nz; ++j) grad_f[j] = kept[1 + j];
    for (std::size_t k = 0; k < m * nz; ++k) jac[k] = kept[1 + nz + k];
    return kept[0] != 0;
  }
  const bool ok = derivatives(z, grad_f, jac);
  if (journal) {
    kept.assign(1 + nz + m * nz, 0.0);
    kept[0] = ok ? 1 : 0;
    if (ok) {
      for (std::size_t j = 0; j < nz; ++j) kept[1 + j] = grad_f[j];
      for (std::size_t k = 0; k < m * nz; ++k) kept[1 + nz + k] = jac[k];
    }
    journal->keep(task, "gradient", z, n_, kept);
  }
  return ok;
}

bool DesignProblem::derivatives(const double* z, double* grad_f, double* jac) {
  double f;
  std::vector<double> g(rows_.size());
  // The point's values, not kept for a replay again: the adapters ask eval(z) first, which did.
  if (!values(z, f, g.data(), false)) return false;
  const std::size_t nv = spec_.variables.size(), nz = static_cast<std::size_t>(n());
  // Seed the free parameters: d param / d z_j = (hi - lo) * unit scale.
  DesignParamsTpl<DesignDual> pd = spec_.base.cast<DesignDual>();
  const std::vector<double> x = x_of(z);
  for (std::size_t j = 0; j < nv; ++j) {
    const DesignKey* k = find_design_key(spec_.variables[j].key);
    // DesignKey::index is the key's design field (its position in design_fields()); an array
    // field (actuator_inertia) gets the same seed in every entry.
    DesignDual seed(x[j] * k->scale);
    seed.d[j] = (spec_.variables[j].hi - spec_.variables[j].lo) * k->scale;
    set_design_value(pd, k->index, seed);
  }
  // Only the parts the problem's metrics read: the link clearance for its metric, the split for
  // the split's metrics (the others come out NaN, never read).
  GradientRequest want{false, false};
  auto need = [&](const std::string& name) {
    if (const MetricDef* d = find_optimizable(name)) {
      want.clearance = want.clearance || d->sample == SampleQuantity::Clearance;
      want.split = want.split || d->needs_split;
    }
  };
  if (!lin_) need(spec_.objective);
  for (const Bound& b : spec_.constraints) need(b.metric);
  for (const std::string& m : spec_.lin_metrics) need(m);
  if (!tg_) tg_ = std::make_shared<TrajectoryGradient>();
  TrajectoryGradient& tg = *tg_;
  trajectory_gradient(pd, *spec_.samples, spec_.eval, tg, ParallelForEach{}, best_gradient_isa(),
                      want);
  std::optional<DesignDual> gci;
  auto metric_dual = [&](const std::string& name) -> DesignDual {
    const MetricDef* d = find_optimizable(name);
    if (d && d->dual) return tg.*(d->dual);
    if (d && d->name == "gci") {
      if (!gci)
        gci = workspace_gci_gradient(pd, *spec_.orientations, spec_.eval, ParallelForEach{});
      return *gci;
    }
    throw std::logic_error("no gradient for metric " + name);
  };
  for (std::size_t j = 0; j < nz; ++j) grad_f[j] = 0;
  // d(scalarization values)/dz: AD for smooth metrics, the scale for an epigraph variable.
  std::vector<std::vector<double>> dlv(lin_tvar_.size(), std::vector<double>(nz, 0.0));
  for (std::size_t m = 0; m < lin_tvar_.size(); ++m) {
    if (lin_tvar_[m] >= 0) {
      dlv[m][static_cast<std::size_t>(lin_tvar_[m])] = lin_scale_[m];
    } else {
      const DesignDual d = metric_dual(spec_.lin_metrics[m]);
      for (std::size_t j = 0; j < nv; ++j) dlv[m][j] = d.d[j];
    }
  }
  auto linear_grad = [&](const LinearForm& form, double* out) {
    for (std::size_t m = 0; m < dlv.size(); ++m)
      for (std::size_t j = 0; j < nz; ++j) out[j] += form.coef[m] * dlv[m][j];
  };
  if (lin_) {
    linear_grad(*spec_.lin_objective, grad_f);
  } else if (epigraph_t_) {
    grad_f[nv] = spec_.maximize ? -1 : 1;
  } else {
    const DesignDual o = metric_dual(spec_.objective);
    for (std::size_t j = 0; j < nv; ++j) grad_f[j] = (spec_.maximize ? -o.d[j] : o.d[j]) / f_scale_;
  }
  auto var_name = [&](std::size_t j) {
    return j < nv ? spec_.variables[j].key : std::string("an epigraph variable");
  };
  for (std::size_t j = 0; j < nz; ++j)
    if (!std::isfinite(grad_f[j]))
      fault_last("non_finite_gradient: d(objective)/d(" + var_name(j) + ") is " + num(grad_f[j]));
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    const Row& w = rows_[r];
    double* row = jac + r * nz;
    for (std::size_t j = 0; j < nz; ++j) row[j] = 0;
    const std::size_t tv = w.tvar >= 0 ? static_cast<std::size_t>(w.tvar) : 0;
    const double t = w.tvar >= 0 ? z[tv] : 0.0;
    switch (w.kind) {
      case Row::Metric: {
        const DesignDual m =
            metric_dual(spec_.constraints[static_cast<std::size_t>(w.bound)].metric);
        for (std::size_t j = 0; j < nv; ++j) row[j] = (w.side < 0 ? -m.d[j] : m.d[j]) / w.scale;
        break;
      }
      case Row::Linear:
        linear_grad(spec_.lin_constraints[static_cast<std::size_t>(w.bound)], row);
        break;
      case Row::Sample: {
        const DesignDual& q = sample_dual(w.q, tg, w.sample, w.leg);
        if (of_absolute_value(w.q)) {
          for (std::size_t j = 0; j < nv; ++j) row[j] = 2 * q.v * q.d[j] / (w.scale * w.scale);
          if (w.tvar >= 0) row[tv] = -2 * t;
        } else if (w.side > 0) {
          for (std::size_t j = 0; j < nv; ++j) row[j] = q.d[j] / w.scale;
          if (w.tvar >= 0) row[tv] = -1;
        } else {
          const double div = w.tvar >= 0 || w.scale > 0 ? w.scale : 1.0;
          for (std::size_t j = 0; j < nv; ++j) row[j] = -q.d[j] / div;
          if (w.tvar >= 0) row[tv] = 1;
        }
        break;
      }
    }
    for (std::size_t j = 0; j < nz; ++j)
      if (!std::isfinite(row[j]))
        fault_last("non_finite_gradient: d(" + row_name(r) + ")/d(" + var_name(j) + ") is " +
                   num(row[j]));
  }
  return true;
}

}  // namespace spm::optim
