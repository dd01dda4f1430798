// The mechanism as a MultiObjectiveProblem: objectives are metrics (each minimized or
// maximized), subproblems are optimize() runs of the scalarized ProblemSpec.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "spm/optim/multistart.hpp"
#include "spm/optim/pareto_methods.hpp"
#include "spm/optim/problem.hpp"
#include "spm/optim/run_context.hpp"

namespace spm::optim {

struct ObjectiveSpec {
  std::string metric;
  bool maximize = false;
};

class DesignMultiObjective : public MultiObjectiveProblem {
 public:
  /// `base`: variables, bounds, constraints, trajectory; its objective fields are ignored.
  /// `run`: where its tasks (subproblem labels + "/", "nsga2", under run's prefix) are
  /// recorded, and its stop signal.
  DesignMultiObjective(ProblemSpec base, std::vector<ObjectiveSpec> objectives,
                       SolverOptions solver, int threads, RunContext run = {});
  int objectives() const override { return static_cast<int>(objectives_.size()); }
  std::vector<double> lower() const override;
  std::vector<double> upper() const override;
  std::vector<double> start() const override { return base_.start(); }
  bool concurrent() const override { return solver_.algorithm != "ipopt"; }
  std::vector<Candidate> solve(const Scalarization& s, const std::vector<double>& start,
                               int extra_starts, std::uint64_t seed) override;
  /// evaluate_batch() of one point.
  Candidate evaluate(const std::vector<double>& x) override;
  /// The batch's points in parallel (threads), each recorded under its sequence number (the
  /// order of the batch, as evaluate() one after another would give), the model part of those
  /// the journal does not hold from model_batch() when set (MPI ranks), else here.
  std::vector<Candidate> evaluate_batch(const std::vector<std::vector<double>>& xs) override;
  /// Computes the model part (model_point) of a batch of points elsewhere (the other ranks of
  /// an MPI job); the results in order.
  using ModelBatch =
      std::function<std::vector<PointEval>(const std::vector<std::vector<double>>& xs)>;
  void set_model_batch(ModelBatch f) { model_batch_ = std::move(f); }
  /// Runs some subproblems of a batch elsewhere (the ranks of an MPI job): given the batch and
  /// the indices of those whose first start the journal does not hold as finished, it solves
  /// each (solve() of a problem built alike, in whichever process) so that the journal holds
  /// its starts finished afterwards (unfinished when the run was stopped), calling `solved`
  /// as each is.
  using SolveFarm =
      std::function<void(const std::vector<SolveTask>& tasks, const std::vector<std::size_t>& todo,
                         const std::function<void()>& solved)>;
  void set_solve_farm(SolveFarm f) { solve_farm_ = std::move(f); }
  /// With a SolveFarm (and a journal): the unfinished subproblems through it first, then every
  /// subproblem here, taken from the journal; else MultiObjectiveProblem::solve_batch.
  std::vector<std::vector<Candidate>> solve_batch(
      const std::vector<SolveTask>& tasks, int threads,
      const std::function<void()>& solved = nullptr) override;
  std::optional<std::vector<Candidate>> finished_evaluations() override;
  void evaluations_finished() override;
  /// The algorithm's max_evals, times kGradientEvaluationCost for a gradient-based one, plus the
  /// start point's evaluation that optimize() makes for the objective's scale.
  std::size_t solve_cost_bound(int max_evals = 0) const override;
  std::size_t gradient_evaluations() const override { return gradient_evals_.load(); }
  std::size_t unrecorded_evaluations() const override { return unrecorded_.load(); }

  /// Minimized objective vector of an evaluation (NaN entries when it cannot follow the path).
  ObjectiveVector objective_vector(const PointEval& p) const;
  const ProblemSpec& base() const { return base_; }
  /// Solver runs (starts of solve()) so far, and those that failed: the solver threw, was
  /// stopped on a NaN or infinite value, or never reached a feasible design.
  std::size_t solver_runs() const { return runs_.load(); }
  std::size_t failed_runs() const { return failed_runs_.load(); }

 private:
  Candidate candidate(const PointEval& p) const;
  ProblemSpec base_;
  RunContext run_;
  std::vector<ObjectiveSpec> objectives_;
  SolverOptions solver_;
  int threads_;
  ModelBatch model_batch_;
  SolveFarm solve_farm_;
  std::atomic<std::size_t> evaluations_{0};  ///< evaluate_batch()'s sequence numbers (NSGA-II)
  std::atomic<std::size_t> runs_{0}, failed_runs_{0};
  std::atomic<std::size_t> gradient_evals_{0};  ///< of every solve() so far
  std::atomic<std::size_t> unrecorded_{0};      ///< optimize()'s start-point evaluations
};

/// Error message if a gradient-based algorithm cannot take this multi-objective problem.
std::optional<std::string> check_pareto_algorithm(const ProblemSpec& base,
                                                  const std::vector<ObjectiveSpec>& objectives,
                                                  const AlgorithmInfo& a);

}  // namespace spm::optim
