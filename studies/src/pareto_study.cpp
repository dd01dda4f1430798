#include "spm/studies/pareto_study.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <ostream>

#include "spm/optim/design_pareto.hpp"
#include "spm/optim/pareto.hpp"
#include "spm/optim/pareto_methods.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/signals.hpp"

namespace spm::studies {

using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct MethodOutcome {
  std::string name;
  optim::ParetoRun run;
  std::string error;
  std::vector<std::size_t> front;  ///< indices into run.candidates (feasible, non-dominated)
  double hypervolume = 0, spacing = 0;
  std::size_t faults = 0;  ///< evaluations that failed (exception, NaN, inf)
  std::size_t solver_runs = 0, failed_runs = 0;
  /// Why its front is not to be trusted (mostly faults or failed runs, no feasible design), or
  /// empty: its hypervolume share is then not shown as a result.
  std::string warning;
};

/// A method whose evaluations are mostly faults, or whose solver runs mostly failed, explored
/// little of the design space: its front says more about the failures than about the designs.
std::string method_warning(const MethodOutcome& o) {
  const std::size_t n = o.run.candidates.size();
  if (n == 0) return o.error.empty() ? "no evaluation" : "the method stopped: " + o.error;
  if (2 * o.faults > n)
    return std::to_string(o.faults) + " of its " + std::to_string(n) +
           " evaluations are faults (an exception, a NaN or infinite value)";
  if (o.solver_runs > 0 && 2 * o.failed_runs > o.solver_runs)
    return std::to_string(o.failed_runs) + " of its " + std::to_string(o.solver_runs) +
           " solver runs failed";
  if (!o.error.empty()) return "the method stopped: " + o.error;
  if (o.front.empty()) return "no feasible design";
  return "";
}

struct FrontPoint {
  std::size_t method;  ///< index into the outcomes
  std::size_t cand;    ///< index into that method's candidates
  optim::PointEval eval;
};

std::string join_modes(const json& a) {
  std::string s;
  for (std::size_t i = 0; i < a.size(); ++i) s += (i ? " " : "") + a[i].dump();
  return s;
}

}  // namespace

int run_pareto_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                     std::ostream& log) {
  const auto t0 = std::chrono::steady_clock::now();
  const ParetoConfig& pc = *cfg.pareto;
  optim::ProblemSpec spec = problem_base(cfg, pc.variables, pc.constraints, pc.constraint_tol);
  spec.objective = pc.objectives.front().metric;
  const std::shared_ptr<optim::Journal> journal(&store, [](optim::Journal*) {});
  const int threads = opts.threads >= 0 ? opts.threads : cfg.threads;
  const std::size_t m = pc.objectives.size();
  auto natural = [&](const optim::ObjectiveVector& f) {
    optim::ObjectiveVector v = f;
    for (std::size_t i = 0; i < m; ++i) v[i] = pc.objectives[i].maximize ? -f[i] : f[i];
    return v;
  };
  if (!opts.quiet)
    log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (pareto, " << pc.methods.size()
        << " method(s))\n";
  std::vector<MethodOutcome> outs;
  int sig = 0;
  std::size_t interrupted_method = pc.methods.size();
  for (const ParetoMethodConfig& mc : pc.methods) {
    MethodOutcome o;
    o.name = mc.name == "nsga2" ? mc.name : mc.name + " (" + mc.algorithm.solver.algorithm + ")";
    const auto tm = std::chrono::steady_clock::now();
    optim::ProblemSpec mspec = spec;
    mspec.journal = journal;
    mspec.task_prefix = "method " + std::to_string(outs.size()) + " " + mc.name + "/";
    try {
      optim::DesignMultiObjective problem(mspec, pc.objectives, mc.algorithm.solver, threads);
      optim::ParetoOptions po;
      po.method = mc.name;
      po.points = mc.points;
      po.starts_per_point = mc.starts_per_point;
      po.seed = mc.seed;
      po.threads = threads;
      po.generations = mc.generations;
      const bool tty = ::isatty(STDOUT_FILENO) != 0;
      std::mutex print;
      if (!opts.quiet)
        po.progress = [&](int d, int total) {
          std::lock_guard<std::mutex> l(print);
          if (tty)
            log << "\r  " << mc.name << ": subproblems " << d << "/" << total << std::flush;
          else if (d == total || d % 10 == 0)
            log << "  " << mc.name << ": subproblems " << d << "/" << total << "\n" << std::flush;
        };
      if (mc.anchor_starts) po.anchor_starts = *mc.anchor_starts;
      o.run = optim::run_pareto(problem, po);
      o.error = o.run.error;
      o.solver_runs = problem.solver_runs();
      o.failed_runs = problem.failed_runs();
      if (!opts.quiet && tty) log << "\r";
    } catch (const optim::Interrupted&) {
      sig = stop_signal();
      interrupted_method = outs.size();
      if (!opts.quiet) log << "\n  " << o.name << ": interrupted by " << signal_name(sig) << "\n";
      break;
    } catch (const optim::JournalError&) {
      throw;  // the store failed: fatal, not a method's error
    } catch (const std::exception& e) {
      o.error = e.what();
    }
    if (o.run.seconds == 0)
      o.run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tm).count();
    std::vector<optim::ObjectiveVector> f;
    for (const auto& c : o.run.candidates)
      f.push_back(c.feasible ? c.f
                             : optim::ObjectiveVector(m, std::numeric_limits<double>::quiet_NaN()));
    o.front = optim::non_dominated(f);
    for (const auto& c : o.run.candidates) o.faults += c.fault ? 1 : 0;
    o.warning = method_warning(o);
    outs.push_back(std::move(o));
    if (!opts.quiet) {
      const auto& r = outs.back();
      log << "  " << r.name << ": " << r.run.candidates.size() << " evaluations ("
          << plural(r.faults, "fault") << "), " << r.front.size() << " points on its front, "
          << fmtg(r.run.seconds, 4) << " s";
      if (r.solver_runs > 0)
        log << ", " << r.failed_runs << " of " << plural(r.solver_runs, "solver run") << " failed";
      log << (r.error.empty() ? "" : " (" + r.error + ")") << "\n";
      if (!r.warning.empty())
        log << "  WARNING: " << r.name << ": " << r.warning
            << "; its front is not a result and its hypervolume share is not shown\n";
    }
  }
  std::string partial;
  if (sig) {
    partial = std::string("The study was stopped by ") + signal_name(sig) + " during method " +
              std::to_string(interrupted_method) + " (" + pc.methods[interrupted_method].name +
              "): " + std::to_string(outs.size()) + " of " + std::to_string(pc.methods.size()) +
              " methods finished; the front and the tables cover those only.";
  }
  // The merged front: every feasible evaluation of every method, non-dominated, duplicates once.
  std::vector<optim::ObjectiveVector> all;
  std::vector<std::pair<std::size_t, std::size_t>> where;
  for (std::size_t k = 0; k < outs.size(); ++k)
    for (std::size_t i : outs[k].front) {
      all.push_back(outs[k].run.candidates[i].f);
      where.push_back({k, i});
    }
  const std::vector<std::size_t> merged = optim::non_dominated(all);
  std::vector<optim::ObjectiveVector> merged_f;
  for (std::size_t i : merged) merged_f.push_back(all[i]);
  // Reference point (minimized coordinates): the config's, or the merged front's nadir + 10%.
  optim::ObjectiveVector ref;
  if (pc.reference_point) {
    ref = *pc.reference_point;
    for (std::size_t i = 0; i < m; ++i)
      if (pc.objectives[i].maximize) ref[i] = -ref[i];
  } else if (!merged_f.empty()) {
    ref = optim::padded_nadir(merged_f, 0.1);
  }
  double hv_merged = 0;
  if (!ref.empty()) {
    hv_merged = optim::hypervolume(merged_f, ref);
    for (auto& o : outs) {
      std::vector<optim::ObjectiveVector> fr;
      for (std::size_t i : o.front) fr.push_back(o.run.candidates[i].f);
      o.hypervolume = optim::hypervolume(fr, ref);
      o.spacing = optim::spacing(fr);
    }
  }
  // Front designs, re-evaluated for every metric; the baseline (the design block) and the knee.
  std::vector<FrontPoint> front;
  for (std::size_t i : merged) {
    const auto [k, c] = where[i];
    front.push_back({k, c, optim::evaluate_point(spec, outs[k].run.candidates[c].x)});
  }
  std::sort(front.begin(), front.end(), [&](const FrontPoint& a, const FrontPoint& b) {
    return outs[a.method].run.candidates[a.cand].f < outs[b.method].run.candidates[b.cand].f;
  });
  const optim::PointEval base = optim::evaluate_point(spec, spec.start());
  optim::DesignMultiObjective view(spec, pc.objectives, optim::SolverOptions{}, 1);
  const optim::ObjectiveVector base_f = view.objective_vector(base);
  std::vector<std::size_t> dominating;
  std::vector<optim::ObjectiveVector> sorted_f;
  for (std::size_t k = 0; k < front.size(); ++k) {
    sorted_f.push_back(outs[front[k].method].run.candidates[front[k].cand].f);
    if (base.design_feasible && optim::dominates(sorted_f.back(), base_f)) dominating.push_back(k);
  }
  const long knee =
      sorted_f.size() >= 2 ? static_cast<long>(optim::knee(sorted_f)) : (sorted_f.empty() ? -1 : 0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const StoreView sv = store_view(store, partial);

  // ---- files
  const auto& block = cfg.resolved["design"];
  std::string fcsv;
  for (auto it = block.begin(); it != block.end(); ++it) fcsv += it.key() + ",";
  for (const MetricDef* mi : optim::optimizable_metrics())
    if (!mi->needs_workspace || spec.orientations) fcsv += std::string(mi->name) + ",";
  fcsv += "method,subproblem\n";
  json jfront = json::array();
  for (std::size_t k = 0; k < front.size(); ++k) {
    const FrontPoint& p = front[k];
    json d = block;  // fixed keys from the design block, the free ones from x
    for (std::size_t j = 0; j < spec.variables.size(); ++j) d[spec.variables[j].key] = p.eval.x[j];
    std::string row;
    for (auto it = d.begin(); it != d.end(); ++it)
      row +=
          (it.value().is_array() ? join_modes(it.value()) : fmt17(it.value().get<double>())) + ",";
    for (const MetricDef* mi : optim::optimizable_metrics())
      if (!mi->needs_workspace || spec.orientations)
        row += fmt17(metric_value(mi->name, p.eval.metrics, p.eval.workspace)) + ",";
    const auto& cand = outs[p.method].run.candidates[p.cand];
    row += outs[p.method].name + "," +
           (cand.subproblem >= 0 ? std::to_string(cand.subproblem) : std::string()) + "\n";
    fcsv += row;
    jfront.push_back({{"design", d},
                      {"objectives", natural(cand.f)},
                      {"metrics", metrics_json(p.eval.metrics, p.eval.workspace)},
                      {"method", outs[p.method].name},
                      {"subproblem", cand.subproblem >= 0 ? json(cand.subproblem) : json(nullptr)},
                      {"dominates_baseline",
                       std::find(dominating.begin(), dominating.end(), k) != dominating.end()},
                      {"knee", static_cast<long>(k) == knee}});
  }
  std::string acsv = "method,subproblem";
  for (const auto& v : spec.variables) acsv += "," + v.key;
  for (const auto& o : pc.objectives) acsv += "," + o.metric;
  acsv += ",feasible\n";
  for (const auto& o : outs)
    for (const auto& c : o.run.candidates) {
      std::string row =
          o.name + "," + (c.subproblem >= 0 ? std::to_string(c.subproblem) : std::string());
      for (double v : c.x) row += "," + fmt17(v);
      const auto nat = natural(c.f);
      for (double v : nat) row += "," + fmt17(v);
      acsv += row + "," + (c.feasible ? "true" : "false") + "\n";
    }
  json jmethods = json::array();
  for (const auto& o : outs)
    jmethods.push_back(
        {{"method", o.name},
         {"evaluations", o.run.candidates.size()},
         {"subproblems", o.run.subproblems},
         {"front_points", o.front.size()},
         {"hypervolume", o.hypervolume},
         {"hypervolume_ratio_to_merged",
          hv_merged > 0 && o.warning.empty() ? json(o.hypervolume / hv_merged) : json(nullptr)},
         {"faults", o.faults},
         {"solver_runs", o.solver_runs},
         {"failed_solver_runs", o.failed_runs},
         {"anchor_starts", o.run.anchor_starts > 0 ? json(o.run.anchor_starts) : json(nullptr)},
         {"warning", o.warning.empty() ? json(nullptr) : json(o.warning)},
         {"spacing", o.spacing},
         {"seconds", o.run.seconds},
         {"error", o.error.empty() ? json(nullptr) : json(o.error)}});
  json jf = {{"tool", {{"name", "spmopt"}, {"version", SPM_VERSION}}},
             {"objectives", cfg.resolved["study"]["objectives"]},
             {"reference_point", ref.empty() ? json(nullptr) : json(natural(ref))},
             {"reference_point_source",
              pc.reference_point ? "config" : "nadir of the merged front padded by 10%"},
             {"hypervolume_merged", hv_merged},
             {"methods", jmethods},
             {"front", jfront},
             {"baseline",
              {{"design", cfg.resolved["design"]},
               {"objectives", base.design_feasible ? json(natural(base_f)) : json(nullptr)},
               {"dominated_by", dominating}}},
             {"knee", knee},
             {"wall_time_s", seconds},
             {"partial", !partial.empty()},
             {"warnings", warnings_json(cfg)},
             {"config", cfg.resolved}};
  if (sig) jf["interrupted_by"] = signal_name(sig);
  jf.update(store_json(sv));
  // ---- report
  std::string html = pareto_report(
      cfg, spec, outs.size(),
      [&](std::size_t k) {
        ParetoMethodView v;
        v.name = outs[k].name;
        v.error = outs[k].error;
        v.evaluations = outs[k].run.candidates.size();
        v.hypervolume = outs[k].hypervolume;
        v.ratio = hv_merged > 0 ? outs[k].hypervolume / hv_merged : 0.0;
        v.faults = outs[k].faults;
        v.solver_runs = outs[k].solver_runs;
        v.failed_runs = outs[k].failed_runs;
        v.warning = outs[k].warning;
        v.spacing = outs[k].spacing;
        v.seconds = outs[k].run.seconds;
        for (std::size_t i : outs[k].front) v.front.push_back(natural(outs[k].run.candidates[i].f));
        return v;
      },
      [&] {
        ParetoFrontView fv;
        for (std::size_t k = 0; k < front.size(); ++k) {
          const auto& cand = outs[front[k].method].run.candidates[front[k].cand];
          fv.points.push_back(natural(cand.f));
          fv.x.push_back(front[k].eval.x);
          fv.method.push_back(outs[front[k].method].name);
        }
        fv.baseline = base.design_feasible ? natural(base_f) : optim::ObjectiveVector{};
        fv.dominating = dominating;
        fv.knee = knee;
        fv.reference = ref.empty() ? optim::ObjectiveVector{} : natural(ref);
        fv.hv_merged = hv_merged;
        return fv;
      }(),
      sv);
  const fs::path out(opts.out_dir);
  const std::string js = jf.dump(2) + "\n";
  write_file_atomic((out / "front.csv").string(), fcsv);
  write_file_atomic((out / "all_evaluations.csv").string(), acsv);
  write_file_atomic((out / "front.json").string(), js);
  write_file_atomic((out / "report.html").string(), html);
  store.close_run(sig ? std::string("interrupted by ") + signal_name(sig) : "complete");
  if (!opts.quiet) {
    if (store.resumed())
      log << "  resumed: " << store.reused() << " evaluations and " << store.replayed()
          << " solver steps taken from the store\n";
    if (sig) log << "  PARTIAL: " << partial << "\n";
    log << "  merged front: " << front.size() << " designs, hypervolume " << fmtg(hv_merged, 8)
        << " (reference " << (pc.reference_point ? "from the config" : "nadir + 10%") << "), "
        << dominating.size() << " dominate the design block; " << fmtg(seconds, 4) << " s\n";
    for (const auto& o : outs) {
      log << "    " << o.name << ": hypervolume " << fmtg(o.hypervolume, 8);
      if (o.warning.empty())
        log << " = " << fmtg(hv_merged > 0 ? 100 * o.hypervolume / hv_merged : 0, 5)
            << "% of the merged front's";
      else
        log << " (share not shown: " << o.warning << ")";
      log << ", " << plural(o.run.candidates.size(), "evaluation") << "\n";
    }
    log << "  report: " << (out / "report.html").string() << "\n";
  }
  return sig ? 128 + sig : 0;
}

}  // namespace spm::studies
