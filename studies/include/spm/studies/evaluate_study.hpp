// The evaluate study: one design over the trajectory (and the workspace), summary.json,
// timeseries.csv, report.html.
#pragma once

#include <iosfwd>
#include <optional>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {

/// An evaluate study's results.
struct EvaluateResult {
  std::vector<PoseSample> samples;  ///< the trajectory, sampled once
  Evaluation ev;
  TimeSeries series;
  std::optional<WorkspaceResult> workspace;
  /// The paper's gravity claim measured: the split's RMS at other radii (same densities).
  struct RadiusRow {
    double radius_m;
    bool feasible;
    double rms_acc, rms_vel, rms_grav;
  };
  std::vector<RadiusRow> radius_scan;
  double wall_s = 0;
  /// A stop was requested (signals.hpp) before it finished: the evaluation, the workspace or the
  /// radius scan is cut short (ev.stopped when the trajectory's own evaluation is).
  bool stopped = false;
};

EvaluateResult run_evaluate(const StudyConfig& cfg);
/// An evaluate study of `design` on the config's trajectory (and workspace). It stops early
/// (`stopped`) once a stop is requested: the trajectory's evaluation every kStopCheckSamples
/// samples (EvalOptions::stop), and between its steps.
EvaluateResult evaluate_design(const StudyConfig& cfg, const DesignParams& design,
                               bool radius_scan);

/// Runs the study, recording its evaluation into `store` (task "evaluate"); returns 0, 128 + the
/// signal that stopped it (the outputs then say they are partial), or kExitOutputsIncomplete.
int run_evaluate_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                       std::ostream& log);

}  // namespace spm::studies
