#include "spm/studies/sweep_study.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <ostream>
#include <stdexcept>

#include "spm/optim/parallel.hpp"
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

const SweepPoint* best_point(const SweepResult& r, const MetricDef& d) {
  const SweepPoint* b = nullptr;
  for (const auto& p : r.points)
    if (p.ev.feasible && (!b || (d.higher_is_better ? sweep_value(p, d) > sweep_value(*b, d)
                                                    : sweep_value(p, d) < sweep_value(*b, d))))
      b = &p;
  return b;
}

SweepResult run_sweep(const StudyConfig& cfg, int threads, StudyStore* store) {
  const auto t0 = std::chrono::steady_clock::now();
  SweepResult r;
  const auto traj = make_trajectory(cfg.trajectory);
  const auto samples = sample(*traj, cfg.trajectory.grid);
  std::vector<Eigen::Matrix3d> orientations;
  if (cfg.workspace) orientations = workspace_orientations(*cfg.workspace);
  std::size_t n = 1;
  for (const auto& ax : cfg.sweep) n *= static_cast<std::size_t>(ax.steps);
  r.points.resize(n);
  r.threads = threads <= 0 ? par::default_concurrency() : threads;
  // With a store, a stop request also ends a point's evaluation within kStopCheckSamples
  // samples (a long trajectory): that point is left undone.
  EvalOptions eval = cfg.eval;
  if (store) eval.stop = &stop_flag();
  par::in_arena(r.threads, [&] {
    par::for_each(n, [&](std::size_t idx) {
      SweepPoint& pt = r.points[idx];
      DesignParams p = cfg.design;
      std::size_t rem = idx;
      pt.values.assign(cfg.sweep.size(), 0.0);
      for (std::size_t a = cfg.sweep.size(); a-- > 0;) {
        const auto& ax = cfg.sweep[a];
        const int k = static_cast<int>(rem % static_cast<std::size_t>(ax.steps));
        rem /= static_cast<std::size_t>(ax.steps);
        pt.values[a] = ax.value(k);
        set_design_key(p, ax.key, pt.values[a]);
      }
      optim::PointEval pe;
      if (store && store->stop_requested()) return;  // left undone: partial
      if (!store || !store->find(pt.values, pe)) {
        const auto te = std::chrono::steady_clock::now();
        pe.x = pt.values;
        try {
          const Model model(p);  // in range by construction of the axes
          Data data(model);
          const Evaluation ev = evaluate_trajectory(model, data, samples, eval);
          if (ev.stopped) return;  // left undone: partial
          pe.design_feasible = ev.feasible;
          pe.infeasibility = ev.infeasibility;
          pe.metrics = ev.metrics;
          if (cfg.workspace) pe.workspace = workspace_gci(model, data, orientations, cfg.eval);
        } catch (const std::exception& e) {  // a fault of this point, not of the sweep
          pe = optim::PointEval{};
          pe.x = pt.values;
          pe.fault = std::string("exception: ") + e.what();
          pe.infeasibility.reason = Reason::NonFiniteInput;
        }
        pe.seconds = seconds_since(te);
      }
      pe.feasible = pe.design_feasible;
      pe.objective = std::numeric_limits<double>::quiet_NaN();
      if (store) store->record("sweep", idx, pe);
      pt.ev.feasible = pe.design_feasible;
      pt.ev.infeasibility = pe.infeasibility;
      pt.ev.metrics = pe.metrics;
      pt.workspace = pe.workspace;
      pt.done = true;
    });
  });
  r.wall_s = seconds_since(t0);
  for (const auto& pt : r.points) r.done += pt.done ? 1 : 0;
  if (store && r.done == n) {
    // The outputs are made of what the store holds (a resume reads the same rows).
    const std::vector<optim::PointEval> rows = store->evaluations("sweep");
    if (rows.size() != n) throw std::logic_error("the store lost sweep points");
    for (std::size_t idx = 0; idx < n; ++idx) {
      SweepPoint& pt = r.points[idx];
      pt.ev.feasible = rows[idx].design_feasible;
      pt.ev.infeasibility = rows[idx].infeasibility;
      pt.ev.metrics = rows[idx].metrics;
      pt.workspace = rows[idx].workspace;
    }
  }
  return r;
}

namespace {

/// The outputs of a stopped sweep: summary.json and a report page that says what is missing.
int finish_partial(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                   const SweepResult& r, std::ostream& log) {
  StudyEnd end;
  end.signal = stop_signal();
  end.partial = stopped_by(end.signal) + ": " + std::to_string(r.done) + " of " +
                std::to_string(r.points.size()) +
                " grid points were evaluated (they are in the store); the sweep's table and plots "
                "need them all.";
  const StoreView sv = store_view(store, end.partial);
  json summary = summary_head(cfg);
  summary["partial"] = true;
  summary["interrupted_by"] = signal_name(end.signal);
  summary["points"] = r.points.size();
  summary["points_done"] = r.done;
  summary.update(store_json(sv));
  summary["warnings"] = warnings_json(cfg);
  summary["config"] = cfg.resolved;
  end.files = {{"summary.json", summary.dump(2) + "\n"},
               {"report.html", sweep_partial_report(cfg, sv)}};
  end.report_line = false;
  return finish_study(store, opts, end, log);
}

/// The best feasible point of each atlas metric: {"value", "at": {key: value}}.
json best_json(const StudyConfig& cfg, const SweepResult& r) {
  json best = json::object();
  for (const MetricDef& d : metric_table()) {
    if (!d.atlas || (d.needs_workspace && !cfg.workspace)) continue;
    const SweepPoint* b = best_point(r, d);
    if (!b) continue;
    json at = json::object();
    for (std::size_t a = 0; a < cfg.sweep.size(); ++a) at[cfg.sweep[a].key] = b->values[a];
    best[std::string(d.name)] = {{"value", sweep_value(*b, d)}, {"at", at}};
  }
  return best;
}

void print_summary(std::ostream& log, const StudyConfig& cfg, const SweepResult& r,
                   std::size_t feasible, const json& best) {
  log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (sweep, " << r.points.size()
      << " points, " << feasible << " feasible, "
      << plural(static_cast<std::size_t>(r.threads), "thread") << ", " << fmtg(r.wall_s, 3)
      << " s)\n";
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
  const SweepResult r = run_sweep(cfg, threads, &store);
  if (r.done < r.points.size()) return finish_partial(cfg, opts, store, r, log);
  std::size_t feasible = 0;
  for (const auto& p : r.points) feasible += p.ev.feasible ? 1 : 0;
  json summary = summary_head(cfg);
  summary["points"] = r.points.size();
  summary["feasible_points"] = feasible;
  summary["threads"] = r.threads;
  summary["wall_time_s"] = r.wall_s;
  const json best = best_json(cfg, r);
  summary["best"] = best;
  summary.update(store_json(store_view(store, "")));
  summary["warnings"] = warnings_json(cfg);
  summary["config"] = cfg.resolved;
  StudyEnd end;
  end.files = {{"sweep.csv", sweep_csv(cfg, r)},
               {"summary.json", summary.dump(2) + "\n"},
               {"report.html", sweep_report(cfg, r)}};
  end.summary = [&](std::ostream& os) { print_summary(os, cfg, r, feasible, best); };
  return finish_study(store, opts, end, log);
}

}  // namespace spm::studies
