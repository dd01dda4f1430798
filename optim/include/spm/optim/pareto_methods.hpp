// Multi-objective methods (all objectives minimized): scalarizations solved as single-objective
// subproblems -- weighted sum, epsilon-constraint, normalized normal constraint (NNC, Messac
// 2003) -- and NSGA-II through pagmo. Generic over the problem, so that the methods are tested on
// known fronts (ZDT) as well as run on the mechanism.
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
  /// Evaluates one point (NSGA-II). Thread-safe.
  virtual Candidate evaluate(const std::vector<double>& x) = 0;
  /// NSGA-II's evaluations, in order, when an earlier run of it finished (resume); else none.
  virtual std::optional<std::vector<Candidate>> finished_evaluations() { return std::nullopt; }
  /// Called when NSGA-II's run has finished (to mark it so durably).
  virtual void evaluations_finished() {}
};

struct ParetoOptions {
  static constexpr int kMaxPoints = 10000, kMaxStarts = 100, kMaxGenerations = 100000;
  static constexpr int kMinPopulation = 8;  ///< NSGA-II's smallest population
  std::string method = "nnc";  ///< "nnc", "epsilon_constraint", "weighted_sum", "nsga2"
  /// Subproblems (scalarizations), in [2, kMaxPoints]; or NSGA-II's population, in
  /// [kMinPopulation, kMaxPoints].
  int points = 21;
  int starts_per_point = 1;  ///< in [1, kMaxStarts]
  /// Starts of each anchor's first solve (each objective minimized alone), in [1, kMaxStarts];
  /// none: starts_per_point + 3 (an anchor fixes the normalization of every subproblem, so it
  /// gets more starts).
  std::optional<int> anchor_starts;
  std::uint64_t seed = 1;
  int threads = 0;        ///< >= 0 (0: all cores)
  int generations = 100;  ///< NSGA-II, in [1, kMaxGenerations]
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
  double seconds = 0;
};

/// Runs `opts.method` on `p`. Deterministic for a seed, whatever the thread count.
ParetoRun run_pareto(MultiObjectiveProblem& p, const ParetoOptions& opts);

/// The weight or hyperplane points: for two objectives `points` evenly in [0, 1]; for three the
/// simplex lattice with the fewest divisions giving at least `points`.
std::vector<ObjectiveVector> simplex_lattice(int objectives, int points);

}  // namespace spm::optim
