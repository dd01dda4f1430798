// The sweep study: every point of a design grid, in parallel, summary.json, sweep.csv and the
// performance atlas (report.html).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/metric_table.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {

/// One grid point as the store gives it back.
struct SweepPoint {
  std::vector<double> values;  ///< one per axis, config units
  Evaluation ev;
  std::optional<WorkspaceResult> workspace;
};

/// A sweep point's value of a metric (NaN where undefined).
double sweep_value(const SweepPoint& p, const MetricDef& d);

/// What the outputs of a sweep need of its points, made a point at a time (in grid order) in
/// memory bounded whatever the grid's size: the counts, the reasons, the best feasible point of
/// each atlas metric (the first of equals), and the atlas binned. An axis of at most kMaxCells
/// steps (one axis) or kMaxCells2 steps (each of two) keeps a cell per step; a longer one is
/// binned into that many cells of cell_steps() consecutive steps. A cell holds the mean of its
/// points' values where the metric shows (feasible, or a design-only metric) and is finite, its
/// points' mean axis values, and whether any point of it shows the metric (else it is marked
/// infeasible). A cell of one point is that point.
class SweepSummary {
 public:
  static constexpr int kMaxCells = 2000;
  static constexpr int kMaxCells2 = 100;
  explicit SweepSummary(const StudyConfig& cfg);
  /// Point `idx` of the grid (row-major: the last axis varies fastest).
  void add(std::size_t idx, const SweepPoint& p);

  struct Best {
    bool found = false;
    double value = 0;
    std::vector<double> at;  ///< the axis values
  };
  const std::vector<const MetricDef*>& metrics() const { return metrics_; }  ///< atlas metrics
  const Best& best(std::size_t metric) const { return best_[metric]; }
  std::size_t points() const { return points_; }
  std::size_t feasible() const { return feasible_; }
  const std::map<std::string, std::size_t>& reasons() const { return reasons_; }
  int cells(int axis) const { return cells_[static_cast<std::size_t>(axis)]; }
  int cell_steps(int axis) const { return per_cell_[static_cast<std::size_t>(axis)]; }
  bool binned() const { return per_cell_[0] > 1 || per_cell_[1] > 1; }
  /// Cell c (row-major over the cells): its points' mean value of axis `axis`, the mean of
  /// metric m where it shows (NaN where it does not or is not finite), and whether any point
  /// shows it.
  double cell_coord(std::size_t c, int axis) const;
  /// Where a map draws cell c on `axis`: its points' mean value when the axis is not binned,
  /// else the centre of a full cell on the regular grid of cells (a map's pixels are even; the
  /// last cell of an axis whose steps the cell size does not divide holds fewer points).
  double cell_center(std::size_t c, int axis) const;
  double cell_value(std::size_t c, std::size_t m) const;
  bool cell_shown(std::size_t c, std::size_t m) const;
  std::size_t cell_count() const { return cell_n_.size(); }

 private:
  std::size_t axes_;
  std::array<double, 2> from_{0, 0}, step_{0, 0};  ///< each axis's first value and step
  std::array<int, 2> steps_{1, 1}, cells_{1, 1}, per_cell_{1, 1};
  std::vector<const MetricDef*> metrics_;
  std::vector<Best> best_;
  std::size_t points_ = 0, feasible_ = 0;
  std::map<std::string, std::size_t> reasons_;
  std::vector<std::size_t> cell_n_;                ///< points per cell
  std::vector<double> coord_sum_;                  ///< cell x axis
  std::vector<double> sum_;                        ///< cell x metric: finite shown values
  std::vector<std::uint32_t> finite_n_, shown_n_;  ///< cell x metric
};

struct SweepResult {
  std::size_t points = 0;  ///< grid points
  std::size_t done = 0;    ///< points evaluated or taken from the store
  int threads = 0;         ///< per rank
  int ranks = 1;           ///< MPI ranks that evaluated points (cluster::size())
  /// With several ranks: the chunks rank 0 handed out and the results it got back, in
  /// messages and bytes (printed, not written: the outputs do not depend on the ranks).
  std::uint64_t tasks = 0, task_bytes = 0, results = 0, result_bytes = 0;
  double wall_s = 0;
};

/// Every grid point, in parallel, a chunk of kSweepChunk points at a time: each is recorded in
/// the store (task "sweep", its index) as it is evaluated, taken from the store when an earlier
/// run recorded it, and left undone once a stop is requested. Memory holds one chunk, never the
/// grid: the outputs read the points back from the store (SweepSummary, sweep.csv).
/// With several MPI ranks (spm/studies/cluster.hpp) rank 0 hands the points out
/// kSweepFarmChunk at a time to SweepWorker's on the other ranks and evaluates chunks itself;
/// it alone records them.
SweepResult run_sweep(const StudyConfig& cfg, int threads, StudyStore& store);

/// An MPI worker rank's side of run_sweep: evaluates the chunks rank 0 hands out, on `threads`
/// threads (0: all cores), until rank 0 ends the farm. `cfg` must outlive it.
class SweepWorker {
 public:
  SweepWorker(const StudyConfig& cfg, int threads);
  ~SweepWorker();
  SweepWorker(const SweepWorker&) = delete;
  SweepWorker& operator=(const SweepWorker&) = delete;
  void serve();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
inline constexpr std::size_t kSweepChunk = 4096;
/// With several MPI ranks the points are handed out this many at a time (cluster::farm): a
/// chunk takes a few ms, so the ranks finish within a few ms of each other.
inline constexpr std::size_t kSweepFarmChunk = 32;
/// A sweep evaluates every point on one sampling of the trajectory, kept in memory, when it has
/// at most this many samples (about 250 bytes each); a longer trajectory is sampled again for
/// each point, a block at a time.
inline constexpr std::size_t kSweepSharedSamples = 200000;

/// Runs the study, recording into `store`; returns 0, or 128 + the signal that stopped it (the
/// outputs then say they are partial).
int run_sweep_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                    std::ostream& log);

}  // namespace spm::studies
