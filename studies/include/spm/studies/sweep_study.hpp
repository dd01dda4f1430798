// The sweep study: every point of a design grid, in parallel, summary.json, sweep.csv and the
// performance atlas (report.html).
#pragma once

#include <cstddef>
#include <iosfwd>
#include <optional>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/metric_table.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {

struct SweepPoint {
  std::vector<double> values;  ///< one per axis, config units
  Evaluation ev;
  std::optional<WorkspaceResult> workspace;
  bool done = false;  ///< evaluated (false: the study was stopped first)
};

struct SweepResult {
  std::vector<SweepPoint> points;  ///< row-major: the last axis varies fastest
  int threads = 0;
  double wall_s = 0;
  std::size_t done = 0;  ///< points evaluated
};

/// A sweep point's value of a metric (NaN where undefined).
double sweep_value(const SweepPoint& p, const MetricDef& d);
/// The feasible point with the best value of `d` (the first of equals), or null.
const SweepPoint* best_point(const SweepResult& r, const MetricDef& d);

/// Every grid point, in parallel; with a store, each is recorded (task "sweep", its index), taken
/// from the store when there, and left undone once a stop is requested.
SweepResult run_sweep(const StudyConfig& cfg, int threads, StudyStore* store = nullptr);

/// Runs the study, recording into `store`; returns 0, or 128 + the signal that stopped it (the
/// outputs then say they are partial).
int run_sweep_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                    std::ostream& log);

}  // namespace spm::studies
