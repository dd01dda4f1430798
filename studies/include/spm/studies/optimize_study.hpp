// The optimize study: the config's problem through optim::optimize, result.json, history.csv,
// report.html and a progress display.
#pragma once

#include <iosfwd>

#include "spm/optim/multistart.hpp"
#include "spm/optim/problem.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"

namespace spm::studies {

/// The problem's base a config describes: design, trajectory (sampled), workspace (drawn),
/// evaluation options, the free variables and the bounds.
optim::ProblemSpec problem_base(const StudyConfig& cfg,
                                const std::vector<optim::Variable>& variables,
                                const std::vector<optim::Bound>& constraints,
                                double constraint_tol);
/// The optimization problem of an optimize config.
optim::ProblemSpec make_problem(const StudyConfig& cfg);

/// The config's design block with the free keys set to x (config units): usable as is.
nlohmann::json design_block(const StudyConfig& cfg, const std::vector<double>& x);

/// Runs the study, recording into `store`; returns 0, or 128 + the signal that stopped it (the
/// outputs are then partial).
int run_optimize_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                       std::ostream& log);

/// An MPI worker rank's side of an optimize study's starts farm (cluster::kFarmStarts): runs
/// the starts it is handed, as rank 0's optimize() would, against a journal of its own, and
/// sends rank 0 what they wrote.
class OptimizeWorker {
 public:
  OptimizeWorker(const StudyConfig& cfg, int threads);
  /// Serves the farm of one order (`payload`: the unfinished starts, in order).
  void serve(const std::vector<char>& payload) const;

 private:
  const StudyConfig& cfg_;
  optim::ProblemSpec spec_;
  int threads_;
};

}  // namespace spm::studies
