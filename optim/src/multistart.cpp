#include "spm/optim/multistart.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "spm/halton.hpp"
#include "spm/optim/parallel.hpp"

namespace spm::optim {

namespace {
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
const unsigned kPrimes[8] = {2, 3, 5, 7, 11, 13, 17, 19};

void update_best(std::atomic<double>& best, double v) {
  double cur = best.load();
  while (v < cur && !best.compare_exchange_weak(cur, v)) {
  }
}
}  // namespace

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index) {
  return splitmix64(seed ^ splitmix64(index + 0x632BE59BD9B4E019ull));
}

namespace {
/// Point `k` of the seed-rotated Halton sequence inside the bounds.
std::vector<double> halton_point(const ProblemSpec& spec, std::size_t k, std::uint64_t seed) {
  const std::size_t nv = spec.variables.size();
  std::vector<double> x(nv);
  for (std::size_t j = 0; j < nv; ++j) {
    const double shift =
        static_cast<double>(splitmix64(seed * 0x2545F4914F6CDD1Dull + j) >> 11) * 0x1.0p-53;
    double u = halton(k, kPrimes[j]) + shift;
    u -= std::floor(u);
    const Variable& v = spec.variables[j];
    x[j] = v.lo + u * (v.hi - v.lo);
  }
  return x;
}
constexpr int kRedraws = 20;  // gradient solvers: tries for a start point that follows the path
}  // namespace

std::vector<std::vector<double>> start_points(const ProblemSpec& spec, int starts,
                                              std::uint64_t seed) {
  std::vector<std::vector<double>> pts;
  pts.push_back(spec.start());
  for (int k = 1; k < starts; ++k)
    pts.push_back(halton_point(spec, static_cast<std::size_t>(k), seed));
  return pts;
}

namespace {
/// The starts of one optimize() call: what they share (the problem, the solver, the start
/// points, the journal) and the result each fills in at its own index.
class MultiStart {
 public:
  MultiStart(const ProblemSpec& spec, const SolverOptions& solver, const MultiStartOptions& ms,
             const RunContext& ctx, const AlgorithmInfo& algo, OptimizeResult& out)
      : spec_(spec),
        solver_(solver),
        ms_(ms),
        ctx_(ctx),
        algo_(algo),
        out_(out),
        pts_(start_points(spec, std::max(1, ms.starts), ms.seed)),
        journal_(ctx.journal),
        progress_(ctx.progress),
        elsewhere_(pts_.size(), false) {
    out_.starts.resize(pts_.size());
    for (double v : out_.reference.lin_values)
      lin_scales_.push_back(std::isfinite(v) ? std::abs(v) : 1.0);
  }

  std::size_t size() const { return pts_.size(); }
  bool one_at_a_time() const { return algo_.name == "ipopt"; }
  /// Marks start s as run in another process in this run: taken from the journal, not resumed.
  void ran_elsewhere(std::size_t s) { elsewhere_[s] = true; }

  /// Every start in the arena: Ipopt's one after another (its evaluations run in parallel
  /// inside), the others in parallel.
  void run_all() {
    par::in_arena(out_.threads, [&] {
      if (algo_.name == "ipopt") {
        for (std::size_t s = 0; s < pts_.size(); ++s)
          run_start(s);  // evaluations inside run in parallel
      } else {
        par::for_each(pts_.size(), [&](std::size_t s) { run_start(s); });
      }
    });
  }

  /// Start s: taken from the journal when it finished in an earlier run, else solved and
  /// recorded.
  void run_start(std::size_t s) {
    StartResult& r = out_.starts[s];
    r.index = static_cast<int>(s);
    r.seed = derive_seed(ms_.seed, s);
    r.x_start = pts_[s];
    r.task = start_task(ctx_, s);
    if (journal_ && resume(r)) return;
    DesignProblem problem(spec_, out_.formulation, out_.f_scale, lin_scales_);
    problem.task = r.task;
    problem.run = ctx_;
    problem.max_evaluations = static_cast<std::size_t>(std::max(1, solver_.max_evals));
    problem.on_eval = [&](const PointEval& p) {
      if (!progress_) return;
      ++progress_->evaluations;
      if (p.feasible) update_best(progress_->best_scaled, problem.scaled_objective(p));
    };
    try {
      solve_start(s, problem, r);
    } catch (const Interrupted&) {
      r.interrupted = true;
      r.history = std::move(problem.history);
      return;
    }
    r.end = end_point(r.x_end);
    if (journal_) {
      record(r, problem);
    } else {
      r.history = std::move(problem.history);
    }
    if (progress_) ++progress_->starts_done;
  }

 private:
  /// Fills r from its TaskRecord if the journal holds the task as finished; false if not.
  bool resume(StartResult& r) {
    const auto rec = journal_->finished(r.task);
    if (!rec) return false;
    r.resumed = !elsewhere_[static_cast<std::size_t>(r.index)];
    r.x_start = rec->x_start;
    r.x_end = rec->x_end;
    r.solve.z = rec->z_end;
    r.solve.f = rec->f;
    r.solve.status = rec->status;
    r.solve.used = rec->used;
    r.solve.success = rec->success;
    r.solve.evals = rec->evals;
    r.solve.gradient_evals = rec->gradient_evals;
    r.solve.seconds = rec->seconds;
    r.failed = rec->failed;
    r.error = rec->error;
    r.history = history_of(r.task);
    r.end = end_point(r.x_end);
    if (progress_) {
      progress_->evaluations += r.history.size();
      ++progress_->starts_done;
    }
    return true;
  }

  /// The start point's evaluation, then the solve from it; a start that never reached a
  /// feasible design fails. Throws Interrupted on a stop request.
  void solve_start(std::size_t s, DesignProblem& problem, StartResult& r) {
    std::vector<double> z0;
    const int redraws = evaluate_start_point(s, r.x_start, problem, z0);
    r.x_start = problem.history.back().x;
    SolverOptions so = solver_;
    so.nlopt.seed = r.seed;
    so.max_evals = solver_.max_evals - redraws;
    try {
      if (so.max_evals <= 1) {  // the start point is the whole budget
        r.solve.z = z0;
        r.solve.status = "MAXEVAL_REACHED";
        r.solve.success = true;
        r.solve.used = "(none: max_evals = 1)";
      } else {
        r.solve = solve(problem, z0, so);
      }
      r.x_end = problem.x_of(r.solve.z.data());
      r.failed = !r.solve.success;
    } catch (const Interrupted&) {
      throw;
    } catch (const JournalError&) {
      throw;  // the record failed, not the solver: fatal
    } catch (const NonFiniteError& e) {
      // A NaN or infinite value or derivative: the solver was stopped before it saw it.
      r.failed = true;
      r.error = e.what();
      r.solve.status = "STOPPED_NON_FINITE";
      r.solve.success = false;
      r.solve.used = so.algorithm;
      r.solve.evals = static_cast<int>(problem.history.size());
      r.x_end = r.x_start;
    } catch (const std::exception& e) {
      r.failed = true;
      r.error = e.what();
      r.solve.status = "EXCEPTION";
      r.x_end = r.x_start;
    }
    if (ctx_.stop_requested()) throw Interrupted();
    // A start that never reached a feasible design has not succeeded, whatever its solver's
    // status says (a solver can stop "converged" on infeasible or unevaluable points).
    bool reached = false;
    for (const PointEval& p : problem.history) reached = reached || p.feasible;
    if (!reached && !r.failed) {
      r.failed = true;
      r.solve.success = false;
      r.error = "no feasible design in its " + std::to_string(problem.history.size()) +
                " evaluations (the solver ended with " + r.solve.status + ")";
    }
  }

  /// Evaluates start s's point x (or its redraws), filling z0; returns the number of redraws.
  int evaluate_start_point(std::size_t s, const std::vector<double>& x, DesignProblem& problem,
                           std::vector<double>& z0) const {
    // The solver's first call at z0 is served from the cache. A gradient-based solver cannot
    // start where the model cannot be evaluated: its quasi-random starts are redrawn (further
    // along the same sequence, so deterministically) until one follows the trajectory; the
    // tries are evaluations and count against the budget.
    int redraws = 0;
    PointEval p0 = problem.evaluate_start(x, z0);
    while (algo_.gradient && s > 0 && !p0.design_feasible && redraws < kRedraws &&
           redraws + 1 < solver_.max_evals) {
      ++redraws;
      const std::size_t k =
          pts_.size() + s * static_cast<std::size_t>(kRedraws) + static_cast<std::size_t>(redraws);
      p0 = problem.evaluate_start(halton_point(spec_, k, ms_.seed), z0);
    }
    return redraws;
  }

  /// Records the finished start in the journal; its history is read back from there.
  void record(StartResult& r, const DesignProblem& problem) {
    TaskRecord rec;
    rec.seed = r.seed;
    rec.x_start = r.x_start;
    rec.x_end = r.x_end;
    rec.z_end = r.solve.z;
    rec.f = r.solve.f;
    rec.status = r.solve.status;
    rec.used = r.solve.used;
    rec.error = r.error;
    rec.success = r.solve.success;
    rec.failed = r.failed;
    rec.evals = r.solve.evals;
    rec.gradient_evals = r.solve.gradient_evals;
    rec.seconds = r.solve.seconds;
    rec.evaluations = problem.history.size();
    journal_->finish(r.task, rec);
    r.history = history_of(r.task);
  }

  /// Every evaluation of a finished start, read back from the journal: the outputs are made of
  /// what the journal holds, whether the start ran now or in an earlier run.
  std::vector<PointEval> history_of(const std::string& task) const {
    std::vector<PointEval> h = journal_->evaluations(task);
    for (PointEval& p : h) finish_point(spec_, p);
    return h;
  }

  /// The model at a start's end point: from the journal when it holds the point.
  PointEval end_point(const std::vector<double>& x) const {
    PointEval p;
    if (journal_ && journal_->find(x, p)) {
      finish_point(spec_, p);
      return p;
    }
    return evaluate_point(spec_, x, nullptr, &ctx_);
  }

  const ProblemSpec& spec_;
  const SolverOptions& solver_;
  const MultiStartOptions& ms_;
  const RunContext& ctx_;
  const AlgorithmInfo& algo_;
  OptimizeResult& out_;
  const std::vector<std::vector<double>> pts_;
  std::vector<double> lin_scales_;
  Journal* journal_;
  Progress* progress_;
  std::vector<bool> elsewhere_;  ///< run in another process in this run (not resumed)
};

/// The best feasible evaluation of the finished starts whose solver did not fail (ties: the
/// first found); failed starts only ever give best_of_failed.
void select_best(const ProblemSpec& spec, OptimizeResult& out) {
  for (int pass = 0; pass < 2; ++pass) {
    double best = std::numeric_limits<double>::infinity();
    for (const StartResult& r : out.starts) {
      if (r.interrupted || (pass == 0) == r.failed) continue;
      for (std::size_t k = 0; k < r.history.size(); ++k) {
        const PointEval& p = r.history[k];
        if (!p.feasible) continue;
        const double v = (spec.maximize ? -p.objective : p.objective);
        if (v < best) {
          best = v;
          if (pass == 0) {
            out.found = true;
            out.best_start = r.index;
            out.best_eval = k;
            out.best = p;
          } else {
            out.best_of_failed = p;
            out.best_of_failed_start = r.index;
          }
        }
      }
    }
    if (out.found) break;
  }
}

/// The totals over the starts: interrupted, resumed, evaluations and gradient evaluations.
void add_totals(OptimizeResult& out) {
  for (const StartResult& r : out.starts) {
    out.interrupted = out.interrupted || r.interrupted;
    out.resumed_starts += r.resumed ? 1 : 0;
  }
  for (const StartResult& r : out.starts) {
    out.evaluations += r.history.size();
    out.gradient_evaluations += static_cast<std::size_t>(r.solve.gradient_evals);
  }
}
}  // namespace

std::vector<FieldIssue> MultiStartOptions::validate() const {
  std::vector<FieldIssue> e;
  check_integer(e, "starts", starts, 1, kMaxStarts);
  check_integer(e, "threads", threads, 0);
  return e;
}

namespace {
/// What optimize() and a StartRunner set up alike: the checks, the formulation, the design
/// block's point and the objective's scale.
const AlgorithmInfo& prepare(const ProblemSpec& spec, const SolverOptions& solver,
                             const MultiStartOptions& ms, const RunContext& ctx,
                             OptimizeResult& out, const PointEval* reference = nullptr) {
  // The rules the tests cover, enforced at the entry point.
  throw_if_invalid(spec.validate(), "ProblemSpec");
  throw_if_invalid(solver.validate(), "solver options");
  throw_if_invalid(ms.validate(), "multi-start options");
  const AlgorithmInfo* algo = find_algorithm(solver.algorithm);
  if (const auto why = choose_formulation(spec, *algo, out.formulation))
    throw std::invalid_argument(*why);
  // The design block's point: from the journal when it holds it (a resume, or a start that ran
  // elsewhere began there: rank 0 of an MPI job evaluates nothing twice), else evaluated.
  if (reference)
    out.reference = *reference;
  else if (ctx.journal && ctx.journal->find(spec.start(), out.reference))
    finish_point(spec, out.reference);
  else
    out.reference = evaluate_point(spec, spec.start(), nullptr, &ctx);
  if (out.reference.design_feasible && std::isfinite(out.reference.objective) &&
      out.reference.objective != 0)
    out.f_scale = std::abs(out.reference.objective);
  out.threads = ms.threads <= 0 ? par::default_concurrency() : ms.threads;
  return *algo;
}
}  // namespace

std::string start_task(const RunContext& ctx, std::size_t s) {
  return ctx.task_prefix + "start " + std::to_string(s);
}

OptimizeResult optimize(const ProblemSpec& spec, const SolverOptions& solver,
                        const MultiStartOptions& ms, const RunContext& ctx, const StartFarm& farm) {
  const auto t0 = std::chrono::steady_clock::now();
  OptimizeResult out;
  const AlgorithmInfo& algo = prepare(spec, solver, ms, ctx, out);
  MultiStart starts(spec, solver, ms, ctx, algo, out);
  if (farm && ctx.journal) {
    std::vector<std::size_t> todo;
    for (std::size_t s = 0; s < starts.size(); ++s)
      if (!ctx.journal->finished(start_task(ctx, s))) todo.push_back(s);
    if (!todo.empty()) farm(todo, out.reference);
    for (std::size_t s : todo) starts.ran_elsewhere(s);
  }
  starts.run_all();
  select_best(spec, out);
  add_totals(out);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

struct StartRunner::Impl {
  Impl(const ProblemSpec& spec_, const SolverOptions& solver_, const MultiStartOptions& ms_,
       const RunContext& ctx_, const PointEval* reference)
      : spec(spec_),
        solver(solver_),
        ms(ms_),
        ctx(ctx_),
        algo(prepare(spec, solver, ms, ctx, out, reference)),
        starts(spec, solver, ms, ctx, algo, out) {}
  const ProblemSpec spec;
  const SolverOptions solver;
  const MultiStartOptions ms;
  const RunContext ctx;
  OptimizeResult out;
  const AlgorithmInfo& algo;
  MultiStart starts;
};

StartRunner::StartRunner(const ProblemSpec& spec, const SolverOptions& solver,
                         const MultiStartOptions& ms, const RunContext& ctx,
                         const PointEval* reference)
    : impl_(std::make_unique<Impl>(spec, solver, ms, ctx, reference)) {}
StartRunner::~StartRunner() = default;
std::size_t StartRunner::starts() const { return impl_->starts.size(); }
bool StartRunner::one_at_a_time() const { return impl_->starts.one_at_a_time(); }
void StartRunner::run(std::size_t s) {
  if (s >= starts()) throw std::out_of_range("StartRunner::run: no such start");
  impl_->starts.run_start(s);
  if (impl_->out.starts[s].interrupted) throw Interrupted();
}

}  // namespace spm::optim
