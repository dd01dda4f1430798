// Multi-objective methods (all objectives minimized): scalarizations solved as single-objective
// subproblems -- weighted sum, epsilon-constraint, normalized normal constraint (NNC, Messac
// 2003) --, NSGA-II through pagmo, and a hybrid of both on a budget (NSGA-II's exploration, then
// epsilon-constraint subproblems from its extremes and in the largest gaps of the front). Generic
// over the problem, so that the methods are tested on known fronts (ZDT) as well as run on the
// mechanism.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "spm/optim/pareto.hpp"
#include "spm/validation.hpp"

namespace spm::optim {

/// One evaluated point.
struct Candidate {
  std::vector<double> x;
  ObjectiveVector f;         ///< minimized objectives
  bool feasible = false;     ///< the problem's own constraints hold (not a scalarization's)
  int subproblem = -1;       ///< -1: an anchor solve or NSGA-II
  bool from_failed = false;  ///< evaluated by a solver run that ended with an error status
  bool fault = false;        ///< the evaluation failed (an exception, a NaN or infinite value)
  std::size_t eval = 0;      ///< the problem's index of this evaluation (for its caller's records)
};

/// minimize sum_i weights_i fn_i  subject to  a . fn <= b for each row, where
/// fn_i = (f_i - shift_i) / scale_i.
struct Scalarization {
  ObjectiveVector weights;
  std::vector<std::pair<ObjectiveVector, double>> rows;
  ObjectiveVector shift, scale;
  std::string label;  ///< a name unique within the run ("anchor 0", "subproblem 7")
  /// The solver's first step as a share of each variable's range (NloptSettings::initial_step)
  /// when the start is near the answer; 0: the problem's own setting.
  double initial_step = 0;
  /// At most this many evaluations per start (a short scouting run), 0: the problem's own cap.
  int max_evals = 0;
};

/// One solve() of a batch: the subproblem, its start, its extra starts and their seed.
struct SolveTask {
  Scalarization s;
  std::vector<double> start;
  int extra_starts = 0;
  std::uint64_t seed = 0;
};

class MultiObjectiveProblem {
 public:
  virtual ~MultiObjectiveProblem() = default;
  virtual int objectives() const = 0;
  virtual std::vector<double> lower() const = 0;
  virtual std::vector<double> upper() const = 0;
  virtual std::vector<double> start() const = 0;
  /// Whether solve() may run for several subproblems at once (false for Ipopt).
  virtual bool concurrent() const = 0;
  /// Solves `s` from `start` (plus `extra_starts` quasi-random ones drawn from `seed`),
  /// returning every point evaluated. Thread-safe when concurrent().
  virtual std::vector<Candidate> solve(const Scalarization& s, const std::vector<double>& start,
                                       int extra_starts, std::uint64_t seed) = 0;
  /// Solves a batch of subproblems, the results in order: the same as solve() on each, which
  /// is what this default does, in parallel on `threads` when concurrent(), else one after
  /// another. `solved` (if set) is called as each is solved (possibly concurrently).
  virtual std::vector<std::vector<Candidate>> solve_batch(
      const std::vector<SolveTask>& tasks, int threads,
      const std::function<void()>& solved = nullptr);
  /// Evaluates one point (NSGA-II). Thread-safe.
  virtual Candidate evaluate(const std::vector<double>& x) = 0;
  /// Evaluates a batch of points (NSGA-II's population, its offspring), the results in order:
  /// the same as evaluate() on each in turn, which is what this default does.
  virtual std::vector<Candidate> evaluate_batch(const std::vector<std::vector<double>>& xs) {
    std::vector<Candidate> out;
    out.reserve(xs.size());
    for (const auto& x : xs) out.push_back(evaluate(x));
    return out;
  }
  /// NSGA-II's evaluations, in order, when an earlier run of it finished (resume); else none.
  virtual std::optional<std::vector<Candidate>> finished_evaluations() { return std::nullopt; }
  /// Called when NSGA-II's run has finished (to mark it so durably).
  virtual void evaluations_finished() {}
  /// The most one start of solve() can cost, in model evaluations (an evaluation with its
  /// gradient counted as kGradientEvaluationCost), with at most `max_evals` evaluations when it
  /// is positive (Scalarization::max_evals); 0 when unknown (the hybrid method needs it).
  virtual std::size_t solve_cost_bound(int max_evals = 0) const {
    (void)max_evals;
    return 0;
  }
  /// The gradient evaluations of every solve() so far (0 for a derivative-free problem).
  virtual std::size_t gradient_evaluations() const { return 0; }
  /// Model evaluations of every solve() so far that are not among its candidates (the start
  /// point's evaluation that sets a solve's objective scale).
  virtual std::size_t unrecorded_evaluations() const { return 0; }
};

/// Points of `dim` coordinates each, from their concatenation (a batch as pagmo and the MPI
/// ranks pass it).
std::vector<std::vector<double>> split_points(const std::vector<double>& flat, std::size_t dim);

/// What an evaluation with its exact gradient costs, in plain evaluations of the model: the
/// 8-direction gradient of every metric costs 8.4 times one evaluation with the split
/// (bench_core: BM_PaperTrajectoryGradient / BM_PaperTrajectoryWithSplit), rounded up. Budgets
/// (the hybrid method's `evaluations`) and the fronts suite's cost column count by it.
constexpr std::size_t kGradientEvaluationCost = 9;

struct ParetoOptions {
  static constexpr int kMaxPoints = 10000, kMaxStarts = 100, kMaxGenerations = 100000;
  static constexpr int kMinPopulation = 8;  ///< NSGA-II's smallest population
  static constexpr int kMinBudget = 100, kMaxBudget = 100000000;
  /// "nnc", "epsilon_constraint", "weighted_sum", "nsga2", "hybrid"
  std::string method = "nnc";
  /// Subproblems (scalarizations), in [2, kMaxPoints]; or NSGA-II's population (also the
  /// hybrid's exploration), in [kMinPopulation, kMaxPoints].
  int points = 21;
  int starts_per_point = 1;  ///< in [1, kMaxStarts]
  /// Starts of each anchor's first solve (each objective minimized alone), in [1, kMaxStarts];
  /// none: starts_per_point + 3 (an anchor fixes the normalization of every subproblem, so it
  /// gets more starts).
  std::optional<int> anchor_starts;
  std::uint64_t seed = 1;
  int threads = 0;        ///< >= 0 (0: all cores)
  int generations = 100;  ///< NSGA-II, in [1, kMaxGenerations]
  /// The hybrid's budget, in model evaluations (gradient ones counted at their cost), in
  /// [kMinBudget, kMaxBudget]: its exploration takes population x (generations + 1) of it, each
  /// anchor and gap subproblem at most the problem's solve_cost_bound() per start.
  int evaluations = 2000;
  /// The hybrid's gap subproblems per round (solved together; a fixed number, so that the
  /// rounds do not depend on the thread count), in [1, 1000].
  int round = 8;
  /// Called after each subproblem (done, total); from worker threads, possibly concurrently.
  std::function<void(int, int)> progress;
  /// Every problem, each with its field ("method", "points", ...); run_pareto() throws on any.
  std::vector<FieldIssue> validate() const;
};

struct ParetoRun {
  std::string method;
  std::vector<Candidate> candidates;         ///< every point evaluated, in a fixed order
  ObjectiveVector utopia, nadir;             ///< from the anchors (scalarization methods)
  std::vector<std::vector<double>> anchors;  ///< x of each objective's minimum
  int subproblems = 0;
  int anchor_starts = 0;  ///< the starts each anchor's first solve was given
  /// Why the method stopped early (an anchor found no feasible design): its candidates so far
  /// are kept, the subproblems were not run. Empty when it ran to the end.
  std::string error;
  /// Per subproblem: the index in `candidates` of its solution (feasible, its rows met to 1e-6,
  /// the least scalarized objective, not from a failed solver run), or -1.
  std::vector<long> solutions;
  /// How many of the candidates also computed the exact gradient (each costs
  /// kGradientEvaluationCost plain ones).
  std::size_t gradient_evaluations = 0;
  /// Model evaluations its solves made besides the candidates (MultiObjectiveProblem::
  /// unrecorded_evaluations).
  std::size_t unrecorded_evaluations = 0;
  /// The hybrid's gap subproblems that were skipped as holes of the front: a subproblem at the
  /// same gap found nothing inside it (the front is not connected there).
  int holes_skipped = 0;
  double seconds = 0;
};

/// A run's cost in model evaluations: its candidates, a gradient evaluation at its cost, and the
/// evaluations its solves made besides.
inline std::size_t evaluation_cost(const ParetoRun& r) {
  return r.candidates.size() + (kGradientEvaluationCost - 1) * r.gradient_evaluations +
         r.unrecorded_evaluations;
}

/// The population NSGA-II runs with for `points`: a multiple of 4, at least 8 (pagmo's nsga2).
constexpr long long nsga2_population(long long points) {
  return points < 8 ? 8 : (points + 3) / 4 * 4;
}

/// Runs `opts.method` on `p`. Deterministic for a seed, whatever the thread count.
ParetoRun run_pareto(MultiObjectiveProblem& p, const ParetoOptions& opts);

/// The weight or hyperplane points: for two objectives `points` evenly in [0, 1]; for three the
/// simplex lattice with the fewest divisions giving at least `points`.
std::vector<ObjectiveVector> simplex_lattice(int objectives, int points);

}  // namespace spm::optim
