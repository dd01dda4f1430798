#include "spm/optim/design_pareto.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "spm/optim/design_space.hpp"
#include "spm/optim/parallel.hpp"

namespace spm::optim {

DesignMultiObjective::DesignMultiObjective(ProblemSpec base, std::vector<ObjectiveSpec> objectives,
                                           SolverOptions solver, int threads, RunContext run)
    : base_(std::move(base)),
      run_(std::move(run)),
      objectives_(std::move(objectives)),
      solver_(std::move(solver)),
      threads_(threads) {
  base_.lin_metrics.clear();
  for (const auto& o : objectives_) base_.lin_metrics.push_back(o.metric);
  base_.lin_objective.reset();
  base_.lin_constraints.clear();
}

std::vector<double> DesignMultiObjective::lower() const {
  std::vector<double> v;
  for (const auto& var : base_.variables) v.push_back(var.lo);
  return v;
}
std::vector<double> DesignMultiObjective::upper() const {
  std::vector<double> v;
  for (const auto& var : base_.variables) v.push_back(var.hi);
  return v;
}

ObjectiveVector DesignMultiObjective::objective_vector(const PointEval& p) const {
  ObjectiveVector f(objectives_.size(), std::numeric_limits<double>::quiet_NaN());
  if (!p.design_feasible) return f;
  for (std::size_t i = 0; i < objectives_.size(); ++i) {
    const double v = i < p.lin_values.size()
                         ? p.lin_values[i]
                         : metric_value(objectives_[i].metric, p.metrics, p.workspace);
    f[i] = objectives_[i].maximize ? -v : v;
  }
  return f;
}

Candidate DesignMultiObjective::candidate(const PointEval& p) const {
  Candidate c;
  c.x = p.x;
  c.f = objective_vector(p);
  bool finite = true;
  for (double v : c.f) finite = finite && std::isfinite(v);
  c.feasible = p.design_feasible && finite && p.bound_violation <= base_.constraint_tol;
  c.fault = !p.fault.empty();
  return c;
}

std::vector<Candidate> DesignMultiObjective::solve(const Scalarization& s,
                                                   const std::vector<double>& start,
                                                   int extra_starts, std::uint64_t seed) {
  ProblemSpec sp = base_;
  const std::size_t m = objectives_.size();
  auto form = [&](const ObjectiveVector& a, double b) {
    LinearForm f;
    f.coef.resize(m);
    f.constant = -b;
    for (std::size_t i = 0; i < m; ++i) {
      const double sign = objectives_[i].maximize ? -1.0 : 1.0;
      f.coef[i] = a[i] * sign / s.scale[i];
      f.constant -= a[i] * s.shift[i] / s.scale[i];
    }
    return f;
  };
  sp.lin_objective = form(s.weights, 0.0);
  for (const auto& [a, b] : s.rows) sp.lin_constraints.push_back(form(a, b));
  for (std::size_t j = 0; j < sp.variables.size(); ++j) {
    const Variable& v = sp.variables[j];
    set_design_key(sp.base, v.key, std::min(v.hi, std::max(v.lo, start[j])));
  }
  MultiStartOptions ms;
  ms.starts = 1 + extra_starts;
  ms.seed = seed;
  ms.threads = concurrent() ? 1 : threads_;  // concurrent subproblems: one thread each
  SolverOptions so = solver_;
  if (s.initial_step > 0) so.nlopt.initial_step = s.initial_step;
  if (s.max_evals > 0) so.max_evals = std::min(so.max_evals, s.max_evals);
  const OptimizeResult r = optimize(sp, so, ms, run_.nested(s.label + "/"));
  if (r.interrupted) throw Interrupted();
  std::vector<Candidate> out;
  runs_ += r.starts.size();
  gradient_evals_ += r.gradient_evaluations;
  ++unrecorded_;  // optimize()'s evaluation of the start point (OptimizeResult::reference)
  for (const auto& st : r.starts) failed_runs_ += st.failed ? 1 : 0;
  for (const auto& st : r.starts)
    for (const auto& p : st.history) {
      out.push_back(candidate(p));
      out.back().from_failed = st.failed;
    }
  return out;
}

std::vector<std::vector<Candidate>> DesignMultiObjective::solve_batch(
    const std::vector<SolveTask>& tasks, int threads, const std::function<void()>& solved) {
  if (!solve_farm_ || !run_.journal)
    return MultiObjectiveProblem::solve_batch(tasks, threads, solved);
  std::vector<std::size_t> todo;
  for (std::size_t k = 0; k < tasks.size(); ++k) {
    if (!run_.journal->finished(start_task(run_.nested(tasks[k].s.label + "/"), 0)))
      todo.push_back(k);
    else if (solved)
      solved();  // finished in an earlier run
  }
  if (!todo.empty()) solve_farm_(tasks, todo, solved);
  return MultiObjectiveProblem::solve_batch(tasks, threads);
}

std::size_t DesignMultiObjective::solve_cost_bound(int max_evals) const {
  const AlgorithmInfo* a = find_algorithm(solver_.algorithm);
  const int cap = max_evals > 0 ? std::min(max_evals, solver_.max_evals) : solver_.max_evals;
  const std::size_t n = static_cast<std::size_t>(std::max(1, cap));
  return (a && a->gradient ? n * kGradientEvaluationCost : n) + 1;
}

Candidate DesignMultiObjective::evaluate(const std::vector<double>& x) {
  return evaluate_batch({x}).front();
}

std::vector<Candidate> DesignMultiObjective::evaluate_batch(
    const std::vector<std::vector<double>>& xs) {
  if (run_.stop_requested()) throw Interrupted();
  const std::size_t seq0 = evaluations_.fetch_add(xs.size());
  std::vector<PointEval> ps(xs.size());
  std::vector<std::vector<double>> todo_x;
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < xs.size(); ++i)
    if (!run_.journal || !run_.journal->find(xs[i], ps[i])) {
      todo.push_back(i);
      todo_x.push_back(xs[i]);
    }
  if (model_batch_ && !todo.empty()) {
    std::vector<PointEval> got = model_batch_(todo_x);
    for (std::size_t k = 0; k < todo.size(); ++k) ps[todo[k]] = std::move(got[k]);
  } else {
    par::in_arena(threads_, [&] {
      par::for_each(todo.size(), [&](std::size_t k) {
        ps[todo[k]] = model_point(base_, todo_x[k], nullptr, &run_);
      });
    });
  }
  std::vector<Candidate> out;
  out.reserve(xs.size());
  const std::string task = run_.task_prefix + "nsga2";
  for (std::size_t i = 0; i < xs.size(); ++i) {
    finish_point(base_, ps[i]);
    if (run_.journal) run_.journal->record(task, seq0 + i, ps[i]);
    out.push_back(candidate(ps[i]));
  }
  return out;
}

std::optional<std::vector<Candidate>> DesignMultiObjective::finished_evaluations() {
  Journal* j = run_.journal;
  if (!j || !j->finished(run_.task_prefix + "nsga2")) return std::nullopt;
  std::vector<Candidate> out;
  for (PointEval& p : j->evaluations(run_.task_prefix + "nsga2")) {
    finish_point(base_, p);
    out.push_back(candidate(p));
  }
  return out;
}

void DesignMultiObjective::evaluations_finished() {
  if (!run_.journal) return;
  TaskRecord r;
  r.evaluations = evaluations_.load();
  run_.journal->finish(run_.task_prefix + "nsga2", r);
}

std::optional<std::string> check_pareto_algorithm(const ProblemSpec& base,
                                                  const std::vector<ObjectiveSpec>& objectives,
                                                  const AlgorithmInfo& a) {
  // The scalarizations weigh each (minimized) objective with a non-negative coefficient in the
  // objective and in NNC's and the epsilon-constraint's rows; a maximum can be maximized, or a
  // minimum minimized, by no gradient-based formulation.
  ProblemSpec sp = base;
  sp.lin_metrics.clear();
  LinearForm f;
  for (const auto& o : objectives) {
    sp.lin_metrics.push_back(o.metric);
    f.coef.push_back(o.maximize ? -1.0 : 1.0);
  }
  sp.lin_objective = f;
  Formulation form;
  return choose_formulation(sp, a, form);
}

}  // namespace spm::optim
