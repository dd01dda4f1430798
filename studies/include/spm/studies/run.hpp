// Running a study: evaluate one design or sweep a design grid, write the outputs.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/metric_table.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/store.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {

struct RunOptions {
  std::string out_dir;  ///< created if missing
  int threads = -1;     ///< -1: the config's study.threads; 0: all cores
  bool quiet = false;   ///< no terminal summary
  OutputMode mode = OutputMode::Fresh;
};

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
};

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

/// Every row of the metric table as JSON (null where undefined; workspace rows only with a
/// workspace), with the sample counts.
nlohmann::json metrics_json(const Metrics& m, const std::optional<WorkspaceResult>& ws);

/// A sweep point's value of a metric (NaN where undefined).
double sweep_value(const SweepPoint& p, const MetricDef& d);
/// The feasible point with the best value of `d` (the first of equals), or null.
const SweepPoint* best_point(const SweepResult& r, const MetricDef& d);

EvaluateResult run_evaluate(const StudyConfig& cfg);
/// An evaluate study of `design` on the config's trajectory (and workspace).
EvaluateResult evaluate_design(const StudyConfig& cfg, const DesignParams& design,
                               bool radius_scan);
/// Every grid point, in parallel; with a store, each is recorded (task "sweep", its index), taken
/// from the store when there, and left undone once a stop is requested.
SweepResult run_sweep(const StudyConfig& cfg, int threads, StudyStore* store = nullptr);

/// Runs the study and writes its outputs into opts.out_dir, recording it in the study store
/// there; the terminal summary goes to `log`. Returns 0, or 128 + the signal that stopped it
/// (the outputs then say they are partial). Throws StoreRefused when the store cannot be used as
/// opts.mode asks, std::runtime_error on an output problem.
int run_study(const StudyConfig& cfg, const RunOptions& opts, std::ostream& log);

}  // namespace spm::studies
