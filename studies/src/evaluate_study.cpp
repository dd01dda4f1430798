#include "spm/studies/evaluate_study.hpp"

#include "spm/clearance.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <ostream>

#include "spm/metric_table.hpp"
#include "spm/optim/parallel.hpp"
#include "spm/studies/cluster.hpp"
#include "spm/studies/csv_writers.hpp"
#include "spm/studies/finish.hpp"
#include "spm/studies/html.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/series_summary.hpp"
#include "spm/studies/signals.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;

EvaluateResult run_evaluate(const StudyConfig& cfg) {
  return evaluate_design(cfg, cfg.design, true);
}

namespace {
/// Orientations per part of a workspace (whole chunks of workspace_visit_order's).
constexpr std::size_t kWorkspacePart = 4 * kWorkspaceOrderChunk;

std::size_t workspace_part_count(std::size_t n) {
  return (n + kWorkspacePart - 1) / kWorkspacePart;
}

/// The parts `idx` of a region's workspace, in parallel on `threads` (a Data and the part's
/// orientations each: memory holds no more of the region).
std::vector<WorkspacePart> workspace_parts(const Model& model, const WorkspaceRegion& region,
                                           const EvalOptions& eval, const cluster::Indices& idx,
                                           int threads) {
  std::vector<WorkspacePart> out(idx.size());
  par::in_arena(threads, [&] {
    par::for_each(idx.size(), [&](std::size_t j) {
      Data data(model);
      const std::size_t first = static_cast<std::size_t>(idx[j]) * kWorkspacePart;
      const std::vector<Eigen::Matrix3d> orientations =
          workspace_orientations(region, first, first + kWorkspacePart);
      out[j] = workspace_gci_part(model, data, orientations, eval, 0, orientations.size());
      out[j].first = first;  // a part's results do not depend on where it starts
    });
  });
  return out;
}

cluster::Bytes pack_parts(const std::vector<WorkspacePart>& parts) {
  cluster::Writer w;
  w.put(static_cast<std::uint64_t>(parts.size()));
  for (const WorkspacePart& p : parts) {
    w.put(static_cast<std::uint64_t>(p.first));
    w.put(static_cast<std::uint64_t>(p.reachable));
    w.put(p.link_clearance_deg);
    w.put_vector(p.inv_kappa);
  }
  return std::move(w.b);
}

std::vector<WorkspacePart> unpack_parts(const cluster::Bytes& b) {
  cluster::Reader r{b};
  std::vector<WorkspacePart> parts(static_cast<std::size_t>(r.get<std::uint64_t>()));
  for (WorkspacePart& p : parts) {
    p.first = static_cast<std::size_t>(r.get<std::uint64_t>());
    p.reachable = static_cast<std::size_t>(r.get<std::uint64_t>());
    p.link_clearance_deg = r.get<double>();
    r.get_vector(p.inv_kappa);
  }
  return parts;
}

/// workspace_gci of `model` over the region's orientations, cut into parts computed on `threads`
/// threads and, with `on_ranks`, over the MPI ranks (handed out as ranks finish, as many parts a
/// chunk as a rank has threads; a kFarmWorkspace order: the workers know the design and the
/// orientations from the config). The parts are added in order: workspace_gci's result exactly,
/// however many threads and ranks; memory holds the parts not yet added.
WorkspaceResult workspace_spread(const Model& model, const WorkspaceRegion& region,
                                 const EvalOptions& eval, int threads, bool on_ranks) {
  const std::size_t parts = workspace_part_count(region.samples);
  const std::size_t chunk =
      static_cast<std::size_t>(threads > 0 ? threads : par::default_concurrency());
  WorkspaceSum sum(region.samples);
  std::map<std::size_t, WorkspacePart> pending;  // by first orientation, until its turn
  auto add = [&](WorkspacePart&& p) {
    pending.emplace(p.first, std::move(p));
    for (auto it = pending.begin(); it != pending.end() && it->first == sum.added();
         it = pending.erase(it))
      sum.add(it->second);
  };
  const auto next = cluster::in_chunks(parts, chunk);
  if (on_ranks && cluster::size() > 1) {
    cluster::order_farm(cluster::kFarmWorkspace);
    cluster::farm_tasks(
        next,
        [&](const cluster::Indices& idx) {
          return pack_parts(workspace_parts(model, region, eval, idx, threads));
        },
        [&](const cluster::Indices&, const cluster::Bytes& b) {
          for (WorkspacePart& p : unpack_parts(b)) add(std::move(p));
        },
        [] { return false; }, 2);
  } else {
    cluster::Indices idx;
    while (next(idx))
      for (WorkspacePart& p : workspace_parts(model, region, eval, idx, threads)) add(std::move(p));
  }
  return sum.result();
}
}  // namespace

EvaluateWorker::EvaluateWorker(const StudyConfig& cfg, int threads)
    : cfg_(cfg), threads_(threads) {}

void EvaluateWorker::serve() const {
  if (!cfg_.workspace) throw std::runtime_error("MPI: a workspace order for a config without one");
  const Model model(cfg_.design);
  cluster::serve_tasks([&](const cluster::Indices& idx) {
    return pack_parts(workspace_parts(model, *cfg_.workspace, cfg_.eval, idx, threads_));
  });
}

namespace {
/// Keeps the pose of the first sample and of the first where the link clearance is least.
class DrawnPose final : public SampleSink {
 public:
  explicit DrawnPose(PoseSample& pose) : pose_(pose) {}
  void add(const PoseSample& s, const Data& /*data*/, bool /*split_defined*/,
           double clearance_deg) override {
    if (first_ || clearance_deg < least_) pose_ = s;
    if (clearance_deg < least_) least_ = clearance_deg;
    first_ = false;
  }

 private:
  PoseSample& pose_;
  double least_ = std::numeric_limits<double>::infinity();
  bool first_ = true;
};
}  // namespace

EvaluateResult evaluate_design(const StudyConfig& cfg, const DesignParams& design, bool radius_scan,
                               AtomicFile* csv, int threads, bool on_ranks) {
  const auto t0 = std::chrono::steady_clock::now();
  EvaluateResult r;
  const Model model(design);
  const auto traj = make_trajectory(cfg.trajectory);
  const TimeGrid& grid = cfg.trajectory.grid;
  r.samples = GridSampler(*traj, grid).size();
  r.drawn = traj->pose(std::clamp(grid.t_start, traj->t_min(), traj->t_max()));
  r.drawn.t = grid.t_start;
  Data data(model);
  EvalOptions eval = cfg.eval;
  eval.stop = &stop_flag();  // a stop request ends the evaluation within kStopCheckSamples
  const auto stopped = [&] {
    r.stopped = r.stopped || stop_signal() != 0;
    return r.stopped;
  };
  {
    SeriesSummary summary(r.samples);
    RateStats rates;
    DrawnPose drawn(r.drawn);
    std::optional<TimeseriesCsvSink> csv_sink;
    if (csv) csv_sink.emplace(*csv);
    SinkFan fan;
    fan.push(&summary);
    fan.push(&rates);
    fan.push(&drawn);
    if (csv_sink) fan.push(&*csv_sink);
    r.ev = evaluate_trajectory(model, data, *traj, grid, eval, &fan);
    r.series = summary.series();
    r.series_bucket = summary.bucket_samples();
    r.peak_rate = rates.peak_rate;
    r.peak_accel = rates.peak_accel;
    r.max_rate_step = rates.max_rate_step;
  }
  if (cfg.workspace && !stopped())
    r.workspace = workspace_spread(model, *cfg.workspace, cfg.eval, threads, on_ranks);
  // The gravity term against the inertial terms at other sizes, densities unchanged.
  if (radius_scan)
    for (double scale : {0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0}) {
      if (stopped()) break;
      DesignParams p = design;
      p.radius = design.radius * scale;
      const Model m(p);
      const Evaluation e = evaluate_trajectory(m, data, *traj, grid, eval);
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
  log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (evaluate, " << r.ev.metrics.samples
      << " of " << r.samples << " samples, " << fmtg(r.wall_s * 1e3, 3) << " ms)\n";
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

/// The outputs of an evaluation stopped before it finished: summary.json and a report page that
/// say so; the store holds no evaluation yet.
int finish_partial(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                   const EvaluateResult& r, std::ostream& log) {
  StudyEnd end;
  end.signal = stop_signal();
  end.partial = stopped_by(end.signal) + ": " +
                (r.ev.stopped ? std::to_string(r.ev.metrics.samples) + " of " +
                                    std::to_string(r.samples) + " samples were evaluated; "
                              : std::string("the trajectory was evaluated, the workspace or the "
                                            "radius scan was not; ")) +
                "the metrics, the time series and the plots need the whole evaluation.";
  const StoreView sv = store_view(store, end.partial);
  json summary = summary_head(cfg);
  summary["partial"] = true;
  summary["interrupted_by"] = signal_name(end.signal);
  summary["samples"] = r.samples;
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
  // timeseries.csv streams into its temporary file as the samples are evaluated (run_study
  // checked up front that the disk holds it): memory holds none of it.
  auto csv = std::make_shared<AtomicFile>(
      (std::filesystem::path(opts.out_dir) / "timeseries.csv").string());
  const int threads = opts.threads >= 0 ? opts.threads : cfg.threads;
  const EvaluateResult r = evaluate_design(cfg, cfg.design, true, csv.get(), threads, true);
  if (r.stopped) return finish_partial(cfg, opts, store, r, log);
  store.record("evaluate", 0, store_record(r));
  json summary = summary_head(cfg);
  summary.update(store_json(store_view(store, "")));
  const Model model(cfg.design);
  add_results(summary, cfg, model, r);
  StudyEnd end;
  end.staged.push_back(std::move(csv));
  end.files.emplace_back("summary.json", summary.dump(2) + "\n");
  end.files.emplace_back("report.html", evaluate_report(cfg, model, r));
  end.summary = [&](std::ostream& os) { print_summary(os, cfg, r); };
  return finish_study(store, opts, end, log);
}

}  // namespace spm::studies
