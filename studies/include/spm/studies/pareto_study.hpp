// The Pareto study: each method through optim::run_pareto, the merged non-dominated front,
// hypervolume against one reference point, front.csv, front.json, all_evaluations.csv, report.html.
#pragma once

#include <iosfwd>
#include <vector>

#include "spm/optim/design_pareto.hpp"
#include "spm/optim/pareto.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"

namespace spm::studies {

/// A minimized objective vector in natural units: maximized objectives negated back.
optim::ObjectiveVector natural_units(const std::vector<optim::ObjectiveSpec>& objectives,
                                     const optim::ObjectiveVector& f);

/// Runs the study, recording into `store`; returns 0, or 128 + the signal that stopped it.
/// With several MPI ranks (spm/studies/cluster.hpp), NSGA-II's populations and offspring (of
/// the nsga2 and hybrid methods) are evaluated over the ranks (DesignPointsWorker); the rest
/// runs on rank 0.
int run_pareto_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                     std::ostream& log);

/// An MPI worker rank's side of a design-points farm (cluster::kFarmDesignPoints): the model
/// part of the points an order carries, on `threads` threads (0: all cores).
class DesignPointsWorker {
 public:
  DesignPointsWorker(const StudyConfig& cfg, int threads);
  /// Serves the farm of one order's points (`payload`: the points, concatenated).
  void serve(const std::vector<char>& payload) const;

 private:
  optim::ProblemSpec spec_;
  int threads_;
};

/// An MPI worker rank's side of a Pareto subproblems farm (cluster::kFarmSubproblems): solves
/// the subproblems an order carries, as rank 0's method would, against a journal of its own,
/// and sends rank 0 what they wrote.
class SubproblemWorker {
 public:
  SubproblemWorker(const StudyConfig& cfg, int threads);
  /// Serves the farm of one order (`payload`: which problem and method, and the subproblems).
  void serve(const std::vector<char>& payload) const;

 private:
  const StudyConfig& cfg_;
  optim::ProblemSpec spec_, spec_without_;
  int threads_;
};

}  // namespace spm::studies
