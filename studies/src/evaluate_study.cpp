#include "spm/studies/evaluate_study.hpp"

#include "spm/clearance.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <ostream>

#include "spm/metric_table.hpp"
#include "spm/studies/csv_writers.hpp"
#include "spm/studies/finish.hpp"
#include "spm/studies/html.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/signals.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;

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
  EvalOptions eval = cfg.eval;
  eval.stop = &stop_flag();  // a stop request ends the evaluation within kStopCheckSamples
  const auto stopped = [&] {
    r.stopped = r.stopped || stop_signal() != 0;
    return r.stopped;
  };
  r.ev = evaluate_trajectory(model, data, samples, eval, &r.series);
  if (cfg.workspace && !stopped())
    r.workspace = workspace_gci(model, data, workspace_orientations(*cfg.workspace), cfg.eval);
  // The gravity term against the inertial terms at other sizes, densities unchanged.
  if (radius_scan)
    for (double scale : {0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0}) {
      if (stopped()) break;
      DesignParams p = design;
      p.radius = design.radius * scale;
      const Model m(p);
      const Evaluation e = evaluate_trajectory(m, data, samples, eval);
      if (e.stopped) break;
      r.radius_scan.push_back({p.radius, e.feasible && e.metrics.split_samples > 0,
                               e.metrics.rms_tau_acc_Nm, e.metrics.rms_tau_vel_Nm,
                               e.metrics.rms_tau_grav_Nm});
    }
  stopped();
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

namespace {

/// The evaluation as the store records it (task "evaluate", number 0).
optim::PointEval store_record(const EvaluateResult& r) {
  optim::PointEval pe;
  pe.design_feasible = pe.feasible = r.ev.feasible;
  pe.infeasibility = r.ev.infeasibility;
  pe.metrics = r.ev.metrics;
  pe.workspace = r.workspace;
  pe.objective = std::numeric_limits<double>::quiet_NaN();
  pe.seconds = r.wall_s;
  return pe;
}

json paper_findings_json(const EvaluateResult& r) {
  const PaperFindings f = paper_findings(r);
  const bool split = r.ev.metrics.split_samples > 0;
  auto opt = [&](double v, bool defined) {
    return defined && std::isfinite(v) ? json(v) : json(nullptr);
  };
  return {
      {"rates_smooth_and_singularity_free", f.smooth_and_regular},
      {"gravity_term_small", split ? json(f.gravity_small) : json(nullptr)},
      {"gravity_over_acceleration_rms",
       opt(f.grav_over_acc, split && r.ev.metrics.rms_tau_acc_Nm > 0)},
      {"gravity_over_velocity_rms", opt(f.grav_over_vel, split && r.ev.metrics.rms_tau_vel_Nm > 0)},
      {"speedup_for_acceleration_to_exceed_gravity",
       opt(f.speedup_acc, split && r.ev.metrics.rms_tau_acc_Nm > 0)},
      {"speedup_for_velocity_to_exceed_gravity",
       opt(f.speedup_vel, split && r.ev.metrics.rms_tau_vel_Nm > 0)}};
}

/// summary.json's keys after the head and the store's.
void add_results(json& summary, const StudyConfig& cfg, const Model& model,
                 const EvaluateResult& r) {
  summary["feasible"] = r.ev.feasible;
  if (r.ev.feasible) {
    summary["metrics"] = metrics_json(r.ev.metrics, r.workspace);
  } else {
    summary["infeasible"] = infeasible_json(r.ev.infeasibility);
    summary["metrics"] = nullptr;
    summary["metrics_before_infeasible"] = metrics_json(r.ev.metrics, r.workspace);
  }
  if (const LinkClearanceAt& at = r.ev.metrics.link_clearance_at; at.link_a >= 0)
    summary["link_clearance_at"] = {
        {"t_s", at.t_s}, {"link_a", link_name(at.link_a)}, {"link_b", link_name(at.link_b)}};
  summary["masses_kg"] = {{"proximal_link", model.proximal.mass},
                          {"distal_link", model.distal.mass},
                          {"platform", model.platform_mass},
                          {"payload", model.params().payload_mass},
                          {"moving_total", model.moving_mass}};
  if (cfg.paper_findings) summary["paper_findings"] = paper_findings_json(r);
  summary["wall_time_s"] = r.wall_s;
  summary["warnings"] = warnings_json(cfg);
  summary["config"] = cfg.resolved;
}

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

void print_summary(std::ostream& log, const StudyConfig& cfg, const EvaluateResult& r) {
  log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (evaluate, " << r.series.t.size()
      << " of " << r.samples.size() << " samples, " << fmtg(r.wall_s * 1e3, 3) << " ms)\n";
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

/// Samples [b, e) of a time series.
TimeSeries slice(const TimeSeries& s, std::size_t b, std::size_t e) {
  TimeSeries c;
  auto cut = [&](auto& to, const auto& from) { to.assign(from.begin() + b, from.begin() + e); };
  cut(c.t, s.t);
  cut(c.cond, s.cond);
  cut(c.parallel, s.parallel);
  cut(c.serial, s.serial);
  cut(c.link_clearance_deg, s.link_clearance_deg);
  cut(c.x, s.x);
  cut(c.theta, s.theta);
  cut(c.thetadot, s.thetadot);
  cut(c.thetaddot, s.thetaddot);
  cut(c.tau, s.tau);
  cut(c.tau_acc, s.tau_acc);
  cut(c.tau_vel, s.tau_vel);
  cut(c.tau_grav, s.tau_grav);
  cut(c.split_defined, s.split_defined);
  return c;
}

/// timeseries.csv (timeseries_csv's bytes), made in blocks of samples so that a stop requested
/// meanwhile ends it: nothing then.
std::optional<std::string> timeseries_csv_until_stop(const TimeSeries& s) {
  constexpr std::size_t kBlock = 16384;
  if (s.t.size() <= kBlock) return timeseries_csv(s);
  std::string out;
  for (std::size_t b = 0; b < s.t.size(); b += kBlock) {
    if (stop_signal()) return std::nullopt;
    const std::string part = timeseries_csv(slice(s, b, std::min(s.t.size(), b + kBlock)));
    if (b == 0) {
      out.reserve(part.size() / kBlock * s.t.size() + part.size());
      out += part;
    } else {
      out.append(part, part.find('\n') + 1);  // without the header
    }
  }
  return out;
}

/// The outputs of an evaluation stopped before it finished: summary.json and a report page that
/// say so; the store holds no evaluation yet.
int finish_partial(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                   const EvaluateResult& r, std::ostream& log) {
  StudyEnd end;
  end.signal = stop_signal();
  end.partial = stopped_by(end.signal) + ": " +
                (r.ev.stopped ? std::to_string(r.ev.metrics.samples) + " of " +
                                    std::to_string(r.samples.size()) + " samples were evaluated; "
                              : std::string("the trajectory was evaluated, the workspace or the "
                                            "radius scan was not; ")) +
                "the metrics, the time series and the plots need the whole evaluation.";
  const StoreView sv = store_view(store, end.partial);
  json summary = summary_head(cfg);
  summary["partial"] = true;
  summary["interrupted_by"] = signal_name(end.signal);
  summary["samples"] = r.samples.size();
  summary["samples_evaluated"] = r.ev.metrics.samples;
  summary.update(store_json(sv));
  summary["warnings"] = warnings_json(cfg);
  summary["config"] = cfg.resolved;
  const std::string html = html::head("spmopt report: " + cfg.name + " (partial)") + "<h1>" +
                           html::escape(cfg.name) + ": evaluation</h1>\n" + partial_banner(sv) +
                           store_section(sv) + html::footer(cfg);
  end.files = {{"summary.json", summary.dump(2) + "\n"}, {"report.html", html}};
  end.report_line = false;
  return finish_study(store, opts, end, log);
}

}  // namespace

int run_evaluate_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                       std::ostream& log) {
  const EvaluateResult r = run_evaluate(cfg);
  if (r.stopped) return finish_partial(cfg, opts, store, r, log);
  store.record("evaluate", 0, store_record(r));
  json summary = summary_head(cfg);
  summary.update(store_json(store_view(store, "")));
  const Model model(cfg.design);
  add_results(summary, cfg, model, r);
  StudyEnd end;
  // A stop from here on ends the run in finish_study (the outputs' phase): the CSV is left out.
  if (std::optional<std::string> csv = timeseries_csv_until_stop(r.series))
    end.files.emplace_back("timeseries.csv", std::move(*csv));
  end.files.emplace_back("summary.json", summary.dump(2) + "\n");
  end.files.emplace_back("report.html", evaluate_report(cfg, model, r.samples, r));
  end.summary = [&](std::ostream& os) { print_summary(os, cfg, r); };
  return finish_study(store, opts, end, log);
}

}  // namespace spm::studies
