// The evaluate study: one design over the trajectory (and the workspace), summary.json,
// timeseries.csv, report.html.
#pragma once

#include <iosfwd>
#include <optional>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {

/// An evaluate study's results.
struct EvaluateResult {
  std::size_t samples = 0;  ///< the trajectory's samples (the grid's size)
  Evaluation ev;
  /// The time series for plots, bounded: every sample, or a SeriesSummary's downsampling of them
  /// when there are more than SeriesSummary::kFullSamples (series_bucket samples per bucket).
  TimeSeries series;
  std::size_t series_bucket = 1;  ///< 1: series holds every evaluated sample
  /// The pose the mechanism is drawn at: where the links come closest (the first sample where
  /// link_clearance_deg is attained), the first sample when none was evaluated.
  PoseSample drawn;
  /// Over every evaluated sample: peak |thetadot|, peak |thetaddot|, the largest rate step.
  double peak_rate = 0, peak_accel = 0, max_rate_step = 0;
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
/// An evaluate study of `design` on the config's trajectory (and workspace), in memory bounded
/// whatever the trajectory's length: the samples are made and evaluated a block at a time, and
/// `csv` (when given) receives timeseries.csv as they come. It stops early (`stopped`) once a
/// stop is requested: the trajectory's evaluation every kStopCheckSamples samples
/// (EvalOptions::stop), and between its steps. The workspace (when the config has one) is cut
/// into parts computed on `threads` threads (0: all cores) and, with `on_ranks` (`design` must
/// be the config's own: the workers take it from there), over the ranks of an MPI job: the
/// same result, exactly, however many.
EvaluateResult evaluate_design(const StudyConfig& cfg, const DesignParams& design, bool radius_scan,
                               AtomicFile* csv = nullptr, int threads = 1, bool on_ranks = false);

/// An MPI worker rank's side of an evaluate study's workspace farm (cluster::kFarmWorkspace):
/// the parts of the config's design's workspace it is handed, on `threads` threads.
class EvaluateWorker {
 public:
  EvaluateWorker(const StudyConfig& cfg, int threads);
  void serve() const;

 private:
  const StudyConfig& cfg_;
  int threads_;
};
/// The bytes timeseries.csv takes per sample, about (its rows are 24 numbers of at most 24
/// characters and their commas, 600 at most; rows of the paper trajectory take 477): what a
/// study checks the disk against up front.
inline constexpr double kTimeseriesBytesPerSample = 550;

/// Runs the study, recording its evaluation into `store` (task "evaluate"); returns 0, 128 + the
/// signal that stopped it (the outputs then say they are partial), or kExitOutputsIncomplete.
int run_evaluate_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                       std::ostream& log);

}  // namespace spm::studies
