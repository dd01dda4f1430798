#include "spm/studies/run.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <ostream>

#include "spm/optim/parallel.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/pareto_study.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/signals.hpp"

namespace spm::studies {

using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
json vec_json(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }
json tool_json() { return {{"name", "spmopt"}, {"version", SPM_VERSION}}; }
json infeasible_json(const Infeasibility& inf) {
  return {{"reason", to_string(inf.reason)},
          {"t_s", inf.t},
          {"leg", inf.leg >= 0 ? json(inf.leg + 1) : json(nullptr)},
          {"message", inf.message()}};
}
}  // namespace

json metrics_json(const Metrics& m, const std::optional<WorkspaceResult>& ws) {
  json j = {{"samples", m.samples}, {"split_samples", m.split_samples}};
  const WorkspaceResult* w = ws ? &*ws : nullptr;
  for (const MetricDef& d : metric_table()) {
    const std::string name(d.name);
    if (d.needs_workspace && !w) continue;  // no workspace block: no key
    if (!metric_defined(d, m, w))
      j[name] = nullptr;
    else if (d.vector())
      j[name] = vec_json(m.*d.vec);
    else
      j[name] = metric_value(d, m, w);
  }
  return j;
}

EvaluateResult run_evaluate(const StudyConfig& cfg) {
  return evaluate_design(cfg, cfg.design, true);
}

EvaluateResult evaluate_design(const StudyConfig& cfg, const DesignParams& design,
                               bool radius_scan) {
  const auto t0 = std::chrono::steady_clock::now();
  EvaluateResult r;
  const Model model(design);
  const auto traj = make_trajectory(cfg.trajectory);
  r.samples = sample(*traj, cfg.trajectory.grid);
  const auto& samples = r.samples;
  Data data(model);
  r.ev = evaluate_trajectory(model, data, samples, cfg.eval, &r.series);
  if (cfg.workspace)
    r.workspace = workspace_gci(model, data, workspace_orientations(*cfg.workspace), cfg.eval);
  // The gravity term against the inertial terms at other sizes, densities unchanged.
  if (radius_scan)
    for (double scale : {0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0}) {
      DesignParams p = design;
      p.radius = design.radius * scale;
      const Model m(p);
      const Evaluation e = evaluate_trajectory(m, data, samples, cfg.eval);
      r.radius_scan.push_back({p.radius, e.feasible && e.metrics.split_samples > 0,
                               e.metrics.rms_tau_acc_Nm, e.metrics.rms_tau_vel_Nm,
                               e.metrics.rms_tau_grav_Nm});
    }
  r.wall_s = seconds_since(t0);
  return r;
}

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
          const Evaluation ev = evaluate_trajectory(model, data, samples, cfg.eval);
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

void print_metrics_table(std::ostream& log, const Metrics& m,
                         const std::optional<WorkspaceResult>& ws) {
  const WorkspaceResult* w = ws ? &*ws : nullptr;
  for (const MetricDef& d : metric_table()) {
    if (!metric_defined(d, m, w)) continue;
    std::string v;
    for (int i = 0; i < components(d); ++i)
      v += (i ? ", " : "") + fmtg(metric_component(d, m, w, i), d.digits);
    char buf[200];
    std::snprintf(buf, sizeof buf, "  %-28s %16s %s\n", std::string(d.label).c_str(), v.c_str(),
                  std::string(d.unit).c_str());
    log << buf;
  }
}

}  // namespace

int run_study(const StudyConfig& cfg, const RunOptions& opts, std::ostream& log) {
  const fs::path out(opts.out_dir);
  std::vector<std::string> keys;
  if (cfg.optimize)
    for (const auto& v : cfg.optimize->variables) keys.push_back(v.key);
  if (cfg.pareto)
    for (const auto& v : cfg.pareto->variables) keys.push_back(v.key);
  for (const auto& ax : cfg.sweep) keys.push_back(ax.key);
  StudyStore store(opts.out_dir, cfg, keys, opts.mode == OutputMode::Resume);
  if (!opts.quiet && opts.mode == OutputMode::Resume && !store.resumed())
    log << "spmopt: nothing to resume in " << opts.out_dir << ": starting the study\n";
  if (!opts.quiet && store.resumed())
    log << "spmopt: resuming the study in " << opts.out_dir << " (run " << store.run_number()
        << "): " << store.stored_at_open() << " evaluations and " << store.tasks_at_open()
        << " finished tasks stored\n";
  json summary = {{"tool", tool_json()},
                  {"study", cfg.resolved["study"]},
                  {"seed", nullptr},
                  {"config_file", fs::absolute(cfg.config_path).lexically_normal().string()}};
  if (cfg.kind == StudyKind::Optimize) return run_optimize_study(cfg, opts, store, log);
  if (cfg.kind == StudyKind::Pareto) return run_pareto_study(cfg, opts, store, log);
  int rc = 0;
  if (cfg.kind == StudyKind::Evaluate) {
    const EvaluateResult r = run_evaluate(cfg);
    {
      optim::PointEval pe;
      pe.design_feasible = pe.feasible = r.ev.feasible;
      pe.infeasibility = r.ev.infeasibility;
      pe.metrics = r.ev.metrics;
      pe.workspace = r.workspace;
      pe.objective = std::numeric_limits<double>::quiet_NaN();
      pe.seconds = r.wall_s;
      store.record("evaluate", 0, pe);
    }
    summary.update(store_json(store_view(store, "")));
    const Model model(cfg.design);
    const auto& samples = r.samples;
    summary["feasible"] = r.ev.feasible;
    if (r.ev.feasible) {
      summary["metrics"] = metrics_json(r.ev.metrics, r.workspace);
    } else {
      summary["infeasible"] = infeasible_json(r.ev.infeasibility);
      summary["metrics"] = nullptr;
      summary["metrics_before_infeasible"] = metrics_json(r.ev.metrics, r.workspace);
    }
    summary["masses_kg"] = {{"proximal_link", model.proximal.mass},
                            {"distal_link", model.distal.mass},
                            {"platform", model.platform_mass},
                            {"moving_total", model.moving_mass}};
    const PaperFindings f = paper_findings(r);
    const bool split = r.ev.metrics.split_samples > 0;
    auto opt = [&](double v, bool defined) {
      return defined && std::isfinite(v) ? json(v) : json(nullptr);
    };
    if (cfg.paper_findings)
      summary["paper_findings"] = {
          {"rates_smooth_and_singularity_free", f.smooth_and_regular},
          {"gravity_term_small", split ? json(f.gravity_small) : json(nullptr)},
          {"gravity_over_acceleration_rms",
           opt(f.grav_over_acc, split && r.ev.metrics.rms_tau_acc_Nm > 0)},
          {"gravity_over_velocity_rms",
           opt(f.grav_over_vel, split && r.ev.metrics.rms_tau_vel_Nm > 0)},
          {"speedup_for_acceleration_to_exceed_gravity",
           opt(f.speedup_acc, split && r.ev.metrics.rms_tau_acc_Nm > 0)},
          {"speedup_for_velocity_to_exceed_gravity",
           opt(f.speedup_vel, split && r.ev.metrics.rms_tau_vel_Nm > 0)}};
    summary["wall_time_s"] = r.wall_s;
    summary["warnings"] = warnings_json(cfg);
    summary["config"] = cfg.resolved;
    // Every file's content first, then the writes: a failure leaves the folder as it was.
    const std::string csv = timeseries_csv(r.series), js = summary.dump(2) + "\n",
                      html = evaluate_report(cfg, model, samples, r);
    write_file_atomic((out / "timeseries.csv").string(), csv);
    write_file_atomic((out / "summary.json").string(), js);
    write_file_atomic((out / "report.html").string(), html);
    store.close_run("complete");
    if (!opts.quiet) {
      log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (evaluate, " << r.series.t.size()
          << " of " << samples.size() << " samples, " << fmtg(r.wall_s * 1e3, 3) << " ms)\n";
      if (r.ev.feasible)
        log << "  feasible over the whole trajectory\n";
      else
        log << "  INFEASIBLE: " << r.ev.infeasibility.message() << "\n";
      if (r.ev.metrics.samples == 0)
        log << "  no sample could be evaluated: no metrics\n";
      else {
        if (!r.ev.feasible)
          log << "  metrics over the " << r.ev.metrics.samples << " samples before it:\n";
        print_metrics_table(log, r.ev.metrics, r.workspace);
      }
    }
  } else {
    const int threads = opts.threads >= 0 ? opts.threads : cfg.threads;
    const SweepResult r = run_sweep(cfg, threads, &store);
    if (r.done < r.points.size()) {
      const int sig = stop_signal();
      const std::string partial = std::string("The study was stopped by ") + signal_name(sig) +
                                  ": " + std::to_string(r.done) + " of " +
                                  std::to_string(r.points.size()) +
                                  " grid points were evaluated (they are in the store); the "
                                  "sweep's table and plots need them all.";
      const StoreView sv = store_view(store, partial);
      summary["partial"] = true;
      summary["interrupted_by"] = signal_name(sig);
      summary["points"] = r.points.size();
      summary["points_done"] = r.done;
      summary.update(store_json(sv));
      summary["warnings"] = warnings_json(cfg);
      summary["config"] = cfg.resolved;
      const std::string js = summary.dump(2) + "\n",
                        html =
                            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                            "<title>spmopt report: " +
                            html_escape(cfg.name) + " (partial)</title></head><body>\n<h1>" +
                            html_escape(cfg.name) + ": sweep</h1>\n" + partial_banner(sv) +
                            store_section(sv) + "</body></html>\n";
      write_file_atomic((out / "summary.json").string(), js);
      write_file_atomic((out / "report.html").string(), html);
      store.close_run(std::string("interrupted by ") + signal_name(sig));
      if (!opts.quiet) log << "  PARTIAL: " << partial << "\n";
      return 128 + sig;
    }
    std::size_t feasible = 0;
    for (const auto& p : r.points) feasible += p.ev.feasible ? 1 : 0;
    summary["points"] = r.points.size();
    summary["feasible_points"] = feasible;
    summary["threads"] = r.threads;
    summary["wall_time_s"] = r.wall_s;
    // Best feasible point per metric.
    json best = json::object();
    for (const MetricDef& d : metric_table()) {
      if (!d.atlas || (d.needs_workspace && !cfg.workspace)) continue;
      const SweepPoint* b = best_point(r, d);
      if (!b) continue;
      json at = json::object();
      for (std::size_t a = 0; a < cfg.sweep.size(); ++a) at[cfg.sweep[a].key] = b->values[a];
      best[std::string(d.name)] = {{"value", sweep_value(*b, d)}, {"at", at}};
    }
    summary["best"] = best;
    summary.update(store_json(store_view(store, "")));
    summary["warnings"] = warnings_json(cfg);
    summary["config"] = cfg.resolved;
    const std::string csv = sweep_csv(cfg, r), js = summary.dump(2) + "\n",
                      html = sweep_report(cfg, r);
    write_file_atomic((out / "sweep.csv").string(), csv);
    write_file_atomic((out / "summary.json").string(), js);
    write_file_atomic((out / "report.html").string(), html);
    store.close_run("complete");
    if (!opts.quiet) {
      log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (sweep, " << r.points.size()
          << " points, " << feasible << " feasible, "
          << plural(static_cast<std::size_t>(r.threads), "thread") << ", " << fmtg(r.wall_s, 3)
          << " s)\n";
      for (auto it = best.begin(); it != best.end(); ++it) {
        std::string at;
        for (auto a = it.value()["at"].begin(); a != it.value()["at"].end(); ++a)
          at += (at.empty() ? "" : ", ") + a.key() + " = " + fmtg(a.value().get<double>(), 6);
        char buf[200];
        std::snprintf(buf, sizeof buf, "  best %-20s %14s at %s\n", it.key().c_str(),
                      fmtg(it.value()["value"].get<double>(), 8).c_str(), at.c_str());
        log << buf;
      }
    }
  }
  if (!opts.quiet) log << "  report: " << (out / "report.html").string() << "\n";
  return rc;
}

}  // namespace spm::studies
