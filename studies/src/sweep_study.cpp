#include "spm/studies/sweep_study.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <ostream>
#include <stdexcept>
#include <thread>
#include <utility>

#include "spm/optim/parallel.hpp"
#include "spm/studies/cluster.hpp"
#include "spm/studies/csv_writers.hpp"
#include "spm/studies/finish.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/signals.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

double sweep_value(const SweepPoint& p, const MetricDef& d) {
  return metric_value(d, p.ev.metrics, p.workspace ? &*p.workspace : nullptr);
}

SweepSummary::SweepSummary(const StudyConfig& cfg) : axes_(cfg.sweep.size()) {
  for (const MetricDef& d : metric_table())
    if (d.atlas && (!d.needs_workspace || cfg.workspace)) metrics_.push_back(&d);
  best_.resize(metrics_.size());
  const int max_cells = axes_ == 1 ? kMaxCells : kMaxCells2;
  for (std::size_t a = 0; a < axes_ && a < 2; ++a) {
    steps_[a] = cfg.sweep[a].steps;
    from_[a] = cfg.sweep[a].from;
    step_[a] = steps_[a] > 1 ? (cfg.sweep[a].to - cfg.sweep[a].from) / (steps_[a] - 1) : 0.0;
    per_cell_[a] = (steps_[a] + max_cells - 1) / max_cells;
    cells_[a] = (steps_[a] + per_cell_[a] - 1) / per_cell_[a];
  }
  const auto n = static_cast<std::size_t>(cells_[0]) * static_cast<std::size_t>(cells_[1]);
  cell_n_.assign(n, 0);
  coord_sum_.assign(n * 2, 0.0);
  sum_.assign(n * metrics_.size(), 0.0);
  finite_n_.assign(n * metrics_.size(), 0);
  shown_n_.assign(n * metrics_.size(), 0);
}

void SweepSummary::add(std::size_t idx, const SweepPoint& p) {
  ++points_;
  if (p.ev.feasible)
    ++feasible_;
  else
    ++reasons_[to_string(p.ev.infeasibility.reason)];
  // The grid indices of the point, and its cell.
  std::array<std::size_t, 2> k{0, 0};
  if (axes_ == 1) {
    k[0] = idx;
  } else {
    k[0] = idx / static_cast<std::size_t>(steps_[1]);
    k[1] = idx % static_cast<std::size_t>(steps_[1]);
  }
  const std::size_t c =
      (k[0] / static_cast<std::size_t>(per_cell_[0])) * static_cast<std::size_t>(cells_[1]) +
      k[1] / static_cast<std::size_t>(per_cell_[1]);
  ++cell_n_[c];
  for (std::size_t a = 0; a < axes_ && a < 2; ++a) coord_sum_[c * 2 + a] += p.values[a];
  for (std::size_t m = 0; m < metrics_.size(); ++m) {
    const MetricDef& d = *metrics_[m];
    const double v = sweep_value(p, d);
    if (p.ev.feasible || d.design_only) {
      ++shown_n_[c * metrics_.size() + m];
      if (std::isfinite(v)) {
        sum_[c * metrics_.size() + m] += v;
        ++finite_n_[c * metrics_.size() + m];
      }
    }
    Best& b = best_[m];
    if (p.ev.feasible && (!b.found || (d.higher_is_better ? v > b.value : v < b.value))) {
      b.found = true;
      b.value = v;
      b.at = p.values;
    }
  }
}

double SweepSummary::cell_coord(std::size_t c, int axis) const {
  return coord_sum_[c * 2 + static_cast<std::size_t>(axis)] / static_cast<double>(cell_n_[c]);
}

double SweepSummary::cell_center(std::size_t c, int axis) const {
  const auto a = static_cast<std::size_t>(axis);
  if (per_cell_[a] == 1) return cell_coord(c, axis);
  const std::size_t index =
      a == 0 ? c / static_cast<std::size_t>(cells_[1]) : c % static_cast<std::size_t>(cells_[1]);
  const double k0 = static_cast<double>(index) * per_cell_[a];
  return from_[a] + step_[a] * (k0 + 0.5 * (per_cell_[a] - 1));
}

double SweepSummary::cell_value(std::size_t c, std::size_t m) const {
  const std::uint32_t n = finite_n_[c * metrics_.size() + m];
  return n > 0 ? sum_[c * metrics_.size() + m] / n : std::numeric_limits<double>::quiet_NaN();
}

bool SweepSummary::cell_shown(std::size_t c, std::size_t m) const {
  return shown_n_[c * metrics_.size() + m] > 0;
}

namespace {
/// Records the sweep's points in the store on a thread of its own, so that the evaluating
/// threads never wait for the store: they hand each point over (a short lock, no I/O) and the
/// writer records them (the store writes them a transaction of many rows at a time). The
/// store's first error stops the writer; failed() tells the evaluating threads to stop and
/// finish() rethrows it.
class StoreWriter {
 public:
  explicit StoreWriter(StudyStore& store) : store_(store), thread_([this] { run(); }) {}
  StoreWriter(const StoreWriter&) = delete;
  StoreWriter& operator=(const StoreWriter&) = delete;
  ~StoreWriter() {
    try {
      finish();
    } catch (...) {  // the error was the caller's to get from finish()
    }
  }

  /// Point `seq`, to be recorded. Waits while kMaxQueued points are (the store is slower than
  /// the evaluations: memory stays bounded).
  void push(std::size_t seq, optim::PointEval&& pe) {
    bool wake = false;
    {
      std::unique_lock<std::mutex> l(m_);
      room_.wait(l, [&] { return queue_.size() < kMaxQueued || failed(); });
      queue_.emplace_back(seq, std::move(pe));
      wake = queue_.size() == kWakeAt;  // the writer sleeps until kWakeAt points wait (or done)
    }
    if (wake) cv_.notify_one();
  }
  /// True once recording failed (finish() rethrows why).
  bool failed() const { return failed_.load(std::memory_order_relaxed); }
  /// Records what is still queued, ends the thread and rethrows the store's error if any.
  void finish() {
    {
      std::lock_guard<std::mutex> l(m_);
      done_ = true;
    }
    cv_.notify_one();
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  void run() {
    std::vector<std::pair<std::size_t, optim::PointEval>> batch;
    for (;;) {
      {
        std::unique_lock<std::mutex> l(m_);
        cv_.wait(l, [&] { return done_ || queue_.size() >= kWakeAt; });
        if (queue_.empty()) return;  // done, and nothing left
        batch.swap(queue_);
      }
      room_.notify_all();
      try {
        for (auto& [seq, pe] : batch) store_.record("sweep", seq, pe);
      } catch (...) {
        std::lock_guard<std::mutex> l(m_);
        error_ = std::current_exception();
        failed_.store(true, std::memory_order_relaxed);
        room_.notify_all();
        return;
      }
      batch.clear();
    }
  }

  /// At most this many points wait for the writer (a few of the store's transactions).
  static constexpr std::size_t kMaxQueued = 1024;
  /// The writer is woken once this many points wait, not for each (a futex call per point cost
  /// the evaluating threads about 7% of a sweep's time on one thread).
  static constexpr std::size_t kWakeAt = 64;
  StudyStore& store_;
  std::mutex m_;
  std::condition_variable cv_, room_;
  std::vector<std::pair<std::size_t, optim::PointEval>> queue_;
  bool done_ = false;
  std::atomic<bool> failed_{false};
  std::exception_ptr error_;
  std::thread thread_;  // last: started once the members it uses are
};

/// Point idx of the grid: its axis values and its design.
std::vector<double> grid_values(const StudyConfig& cfg, std::size_t idx, DesignParams& p) {
  std::vector<double> values(cfg.sweep.size(), 0.0);
  std::size_t rem = idx;
  for (std::size_t a = cfg.sweep.size(); a-- > 0;) {
    const auto& ax = cfg.sweep[a];
    const int k = static_cast<int>(rem % static_cast<std::size_t>(ax.steps));
    rem /= static_cast<std::size_t>(ax.steps);
    values[a] = ax.value(k);
    set_design_key(p, ax.key, values[a]);
  }
  return values;
}
}  // namespace

namespace {
/// One grid point's model part, for any rank: the trajectory sampled once (while it is
/// small), the workspace's orientations and visiting order computed once.
class SweepEvaluator {
 public:
  explicit SweepEvaluator(const StudyConfig& cfg)
      : cfg_(cfg), traj_(make_trajectory(cfg.trajectory)), eval_(cfg.eval) {
    if (GridSampler(*traj_, cfg.trajectory.grid).size() <= kSweepSharedSamples)
      samples_ = sample(*traj_, cfg.trajectory.grid);
    if (cfg.workspace) {
      orientations_ = workspace_orientations(*cfg.workspace);
      visit_ = workspace_visit_order(orientations_);
    }
    // A stop request also ends a point's evaluation within kStopCheckSamples samples (a long
    // trajectory): that point is left undone.
    eval_.stop = &stop_flag();
  }

  /// Point idx's model part and time, its x filled; seconds < 0: left undone (a stop).
  optim::PointEval point(std::size_t idx) const {
    DesignParams p = cfg_.design;
    optim::PointEval pe;
    pe.x = grid_values(cfg_, idx, p);
    const auto te = std::chrono::steady_clock::now();
    try {
      const Model model(p);  // in range by construction of the axes
      Data data(model);
      const TimeGrid& grid = cfg_.trajectory.grid;
      const Evaluation ev = samples_.empty() ? evaluate_trajectory(model, data, *traj_, grid, eval_)
                                             : evaluate_trajectory(model, data, samples_, eval_);
      if (ev.stopped) {
        pe.seconds = -1;
        return pe;
      }
      pe.design_feasible = ev.feasible;
      pe.infeasibility = ev.infeasibility;
      pe.metrics = ev.metrics;
      if (cfg_.workspace)
        pe.workspace = workspace_gci(model, data, orientations_, cfg_.eval, visit_);
    } catch (const std::exception& ex) {  // a fault of this point, not of the sweep
      const std::vector<double> x = pe.x;
      pe = optim::PointEval{};
      pe.x = x;
      pe.fault = std::string("exception: ") + ex.what();
      pe.infeasibility.reason = Reason::NonFiniteInput;
    }
    pe.seconds = seconds_since(te);
    return pe;
  }

  /// The points `idx`, in parallel on `threads`; those after a stop request (or `stop()`) are
  /// left undone (seconds < 0).
  std::vector<optim::PointEval> chunk(const cluster::Indices& idx, int threads,
                                      const std::function<bool()>& stop) const {
    std::vector<optim::PointEval> out(idx.size());
    par::in_arena(threads, [&] {
      par::for_each(idx.size(), [&](std::size_t j) {
        if (stop()) {
          out[j].seconds = -1;
          return;
        }
        out[j] = point(static_cast<std::size_t>(idx[j]));
      });
    });
    return out;
  }

 private:
  const StudyConfig& cfg_;
  std::unique_ptr<Trajectory> traj_;
  EvalOptions eval_;
  std::vector<PoseSample> samples_;
  std::vector<Eigen::Matrix3d> orientations_;
  std::vector<std::uint32_t> visit_;  // one visiting order for every design's workspace
};
}  // namespace

struct SweepWorker::Impl {
  SweepEvaluator evaluator;
  int threads;
};

SweepWorker::SweepWorker(const StudyConfig& cfg, int threads)
    : impl_(new Impl{SweepEvaluator(cfg), threads}) {}
SweepWorker::~SweepWorker() = default;

void SweepWorker::serve() {
  cluster::serve_farm([this](const cluster::Indices& idx) {
    return impl_->evaluator.chunk(idx, impl_->threads, [] { return stop_signal() != 0; });
  });
}

SweepResult run_sweep(const StudyConfig& cfg, int threads, StudyStore& store) {
  const auto t0 = std::chrono::steady_clock::now();
  SweepResult r;
  const SweepEvaluator evaluator(cfg);
  std::size_t n = 1;
  for (const auto& ax : cfg.sweep) n *= static_cast<std::size_t>(ax.steps);
  r.points = n;
  r.threads = threads <= 0 ? par::default_concurrency() : threads;
  r.ranks = cluster::size();
  const bool stored_before = store.stored_at_open() > 0;
  std::vector<char> have(kSweepChunk);
  std::size_t done = 0;
  StoreWriter writer(store);
  auto stop = [&] { return store.stop_requested() || writer.failed(); };
  // The points to evaluate, in index order, a chunk at a time: those of a block of
  // kSweepChunk that the store does not hold (memory holds one block's flags, never the grid).
  // One rank evaluates a block's points at once; several hand out small chunks.
  const std::size_t chunk = cluster::size() > 1 ? kSweepFarmChunk : kSweepChunk;
  std::size_t cursor = 0, block_end = 0;
  auto next = [&](cluster::Indices& idx) {
    idx.clear();
    while (idx.size() < chunk && cursor < n) {
      if (cursor == block_end) {
        block_end = std::min(n, cursor + kSweepChunk);
        std::fill(have.begin(), have.end(), 0);
        if (stored_before)
          for (const auto& [seq, pe] : store.stored_range("sweep", cursor, block_end)) {
            have[seq - cursor] = 1;
            ++done;
          }
      }
      if (!have[cursor % kSweepChunk]) idx.push_back(cursor);
      ++cursor;
    }
    return !idx.empty();
  };
  cluster::order_farm();  // the other ranks (if any) serve this farm (SweepWorker)
  const cluster::Traffic before = cluster::traffic();
  cluster::farm(
      next, [&](const cluster::Indices& idx) { return evaluator.chunk(idx, r.threads, stop); },
      [&](std::uint64_t idx, optim::PointEval&& pe) {
        if (pe.seconds < 0) return;  // left undone (a stop): partial
        DesignParams p = cfg.design;
        pe.x = grid_values(cfg, static_cast<std::size_t>(idx), p);
        pe.feasible = pe.design_feasible;
        pe.objective = std::numeric_limits<double>::quiet_NaN();
        writer.push(static_cast<std::size_t>(idx), std::move(pe));
        ++done;
      },
      stop);
  writer.finish();  // every point evaluated is in the store (or its error is thrown)
  const cluster::Traffic after = cluster::traffic();
  r.tasks = after.tasks - before.tasks;
  r.task_bytes = after.task_bytes - before.task_bytes;
  r.results = after.results - before.results;
  r.result_bytes = after.result_bytes - before.result_bytes;
  r.done = done;
  r.wall_s = seconds_since(t0);
  return r;
}

namespace {

/// The outputs of a stopped sweep: summary.json and a report page that says what is missing
/// (`why`; by default, how many points were evaluated).
int finish_partial(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                   const SweepResult& r, std::ostream& log, const std::string& why = "") {
  StudyEnd end;
  end.signal = stop_signal();
  end.partial = !why.empty() ? why
                             : stopped_by(end.signal) + ": " + std::to_string(r.done) + " of " +
                                   std::to_string(r.points) +
                                   " grid points were evaluated (they are in the store); the "
                                   "sweep's table and plots need them all.";
  const StoreView sv = store_view(store, end.partial);
  json summary = summary_head(cfg);
  summary["partial"] = true;
  summary["interrupted_by"] = signal_name(end.signal);
  summary["points"] = r.points;
  summary["points_done"] = r.done;
  summary["partial_reason"] = end.partial;
  summary.update(store_json(sv));
  summary["warnings"] = warnings_json(cfg);
  summary["config"] = cfg.resolved;
  end.files = {{"summary.json", summary.dump(2) + "\n"},
               {"report.html", sweep_partial_report(cfg, sv)}};
  end.report_line = false;
  return finish_study(store, opts, end, log);
}

/// The best feasible point of each atlas metric: {"value", "at": {key: value}}.
json best_json(const StudyConfig& cfg, const SweepSummary& sum) {
  json best = json::object();
  for (std::size_t m = 0; m < sum.metrics().size(); ++m) {
    const SweepSummary::Best& b = sum.best(m);
    if (!b.found) continue;
    json at = json::object();
    for (std::size_t a = 0; a < cfg.sweep.size(); ++a) at[cfg.sweep[a].key] = b.at[a];
    best[std::string(sum.metrics()[m]->name)] = {{"value", b.value}, {"at", at}};
  }
  return best;
}

void print_summary(std::ostream& log, const StudyConfig& cfg, const SweepResult& r,
                   std::size_t feasible, const json& best) {
  log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (sweep, " << r.points << " points, "
      << feasible << " feasible, " << plural(static_cast<std::size_t>(r.threads), "thread") << ", "
      << fmtg(r.wall_s, 3) << " s)\n";
  std::size_t width = 0;  // the names in one column, however long the longest
  for (auto it = best.begin(); it != best.end(); ++it) width = std::max(width, it.key().size());
  for (auto it = best.begin(); it != best.end(); ++it) {
    std::string at;
    for (auto a = it.value()["at"].begin(); a != it.value()["at"].end(); ++a)
      at += (at.empty() ? "" : ", ") + a.key() + " = " + fmtg(a.value().get<double>(), 6);
    const std::string value = fmtg(it.value()["value"].get<double>(), 8);
    log << "  best " << it.key() << std::string(width - it.key().size(), ' ')
        << std::string(value.size() < 15 ? 15 - value.size() : 1, ' ') << value << " at " << at
        << "\n";
  }
}

}  // namespace

int run_sweep_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                    std::ostream& log) {
  const int threads = opts.threads >= 0 ? opts.threads : cfg.threads;
  const SweepResult r = run_sweep(cfg, threads, store);
  if (r.done < r.points) return finish_partial(cfg, opts, store, r, log);
  // The outputs are made of what the store holds (a resume reads the same rows), a row at a
  // time: sweep.csv streams to its temporary file, the report and summary from SweepSummary.
  SweepSummary sum(cfg);
  auto csv =
      std::make_shared<AtomicFile>((std::filesystem::path(opts.out_dir) / "sweep.csv").string());
  csv->write(sweep_csv_header(cfg));
  const std::vector<const MetricDef*> cols = sweep_columns(cfg);
  std::string row;
  SweepPoint pt;
  std::size_t idx = 0;
  bool cut = false;
  const std::size_t read = store.each_evaluation("sweep", [&](const optim::PointEval& pe) {
    if (idx % kSweepChunk == 0 && idx > 0 && stop_signal()) {
      cut = true;
      return false;
    }
    pt.values = pe.x;
    pt.ev.feasible = pe.design_feasible;
    pt.ev.infeasibility = pe.infeasibility;
    pt.ev.metrics = pe.metrics;
    pt.workspace = pe.workspace;
    sum.add(idx++, pt);
    row.clear();
    append_sweep_row(row, cols, pt);
    csv->write(row);
    return true;
  });
  if (cut) return finish_partial(cfg, opts, store, r, log, stopped_in_outputs(stop_signal()));
  if (read != r.points) throw std::logic_error("the store lost sweep points");
  json summary = summary_head(cfg);
  summary["points"] = r.points;
  summary["feasible_points"] = sum.feasible();
  summary["threads"] = r.threads;
  summary["wall_time_s"] = r.wall_s;
  const json best = best_json(cfg, sum);
  summary["best"] = best;
  const StoreView sv = store_view(store, "");
  summary.update(store_json(sv));
  summary["warnings"] = warnings_json(cfg);
  summary["config"] = cfg.resolved;
  StudyEnd end;
  end.staged.push_back(std::move(csv));
  end.files = {{"summary.json", summary.dump(2) + "\n"},
               {"report.html", sweep_report(cfg, r, sum, sv)}};
  const std::size_t feasible = sum.feasible();
  end.summary = [&](std::ostream& os) { print_summary(os, cfg, r, feasible, best); };
  return finish_study(store, opts, end, log);
}

}  // namespace spm::studies
