// Multi-start optimization: each start is an explicit task with its own seed derived from the
// study's, run in parallel on a TBB arena (NLopt) or one after another with parallel
// evaluations inside (Ipopt, never two solves at once). Results do not depend on the thread count.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "spm/optim/nlp.hpp"
#include "spm/optim/problem.hpp"
#include "spm/optim/run_context.hpp"

namespace spm::optim {

struct StartResult {
  int index = 0;
  std::uint64_t seed = 0;
  std::vector<double> x_start, x_end;  ///< config units
  SolveResult solve;                   ///< the solver's status, evaluations, time
  PointEval end;                       ///< the model at x_end
  std::vector<PointEval> history;  ///< every evaluation of this start, in order (the start first)
  bool failed = false;             ///< the solver threw or ended with an error status
  std::string error;
  std::string task;          ///< its name in the journal
  bool resumed = false;      ///< taken from the journal (finished in an earlier run)
  bool interrupted = false;  ///< stopped by a stop request: unfinished, not in the result
};

struct OptimizeResult {
  Formulation formulation = Formulation::Direct;
  double f_scale = 1;   ///< objective scale (its magnitude at the design block's point)
  PointEval reference;  ///< the design block's point
  std::vector<StartResult> starts;
  bool found = false;  ///< some evaluation is feasible
  int best_start = -1;
  std::size_t best_eval = 0;  ///< index in that start's history
  PointEval best;             ///< the best feasible evaluation of a start that did not fail
  /// The best feasible evaluation of the failed starts, when no other start found one: shown
  /// apart, never as the best.
  std::optional<PointEval> best_of_failed;
  int best_of_failed_start = -1;
  /// A stop was requested: the starts marked interrupted did not finish (found/best cover the
  /// finished ones only).
  bool interrupted = false;
  std::size_t resumed_starts = 0;  ///< starts taken from the journal
  int threads = 1;
  double seconds = 0;
  std::size_t evaluations = 0, gradient_evaluations = 0;
};

struct MultiStartOptions {
  static constexpr int kMaxStarts = 1000;
  int starts = 1;  ///< in [1, kMaxStarts]
  std::uint64_t seed = 1;
  int threads = 0;  ///< >= 0 (0: all cores)
  /// Every problem, each with its field ("starts", "threads"); optimize() throws on any.
  std::vector<FieldIssue> validate() const;
};

/// SplitMix64 of (seed, index): the seed of task `index`.
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index);
/// Start 0 is the design block's point; the others a Halton sequence inside the bounds,
/// shifted by a rotation drawn from `seed` (quasi-random, reproducible).
std::vector<std::vector<double>> start_points(const ProblemSpec& spec, int starts,
                                              std::uint64_t seed);

/// The journal's name of start `s` of an optimize() run in `ctx`.
std::string start_task(const RunContext& ctx, std::size_t s);

/// Runs some of an optimize() call's starts in other processes (an MPI job's ranks,
/// studies/cluster.hpp): given the starts the journal does not hold as finished, in order, it
/// runs each (a StartRunner built from the same arguments, in whichever process) so that the
/// journal holds it finished afterwards, or unfinished when the run was stopped. optimize() then
/// takes those starts from the journal, as a resume does, but does not count them as resumed.
/// `reference` is the design block's point as optimize() evaluated it (a StartRunner built with
/// it evaluates it no more).
using StartFarm =
    std::function<void(const std::vector<std::size_t>& starts, const PointEval& reference)>;

/// Throws std::invalid_argument when the spec, the solver options or `ms` are invalid (their
/// validate()), or the algorithm cannot take the problem. `farm` (with a journal only): where the
/// unfinished starts run first.
OptimizeResult optimize(const ProblemSpec& spec, const SolverOptions& solver,
                        const MultiStartOptions& ms, const RunContext& ctx = {},
                        const StartFarm& farm = {});

/// The starts of an optimize() call one at a time, exactly as optimize() runs them, for a
/// process that runs some of them (a StartFarm's worker): built from optimize()'s arguments, it
/// records each start's evaluations and its end in `ctx.journal`.
class StartRunner {
 public:
  /// Throws as optimize() does; evaluates the design block's point (the objective's scale),
  /// unless `reference` gives it (optimize()'s, as a StartFarm receives it).
  StartRunner(const ProblemSpec& spec, const SolverOptions& solver, const MultiStartOptions& ms,
              const RunContext& ctx, const PointEval* reference = nullptr);
  ~StartRunner();
  StartRunner(const StartRunner&) = delete;
  StartRunner& operator=(const StartRunner&) = delete;
  std::size_t starts() const;
  /// Whether the solver is Ipopt (one solve at a time in a process, its evaluations in parallel).
  bool one_at_a_time() const;
  /// Runs start s (in [0, starts())) unless the journal holds it finished. Thread-safe for
  /// different starts unless one_at_a_time(). Throws Interrupted when the run was stopped (the
  /// start's evaluations so far are recorded).
  void run(std::size_t s);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spm::optim
