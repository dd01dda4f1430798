#include "spm/studies/optimize_study.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <ostream>
#include <thread>

#include "spm/optim/parallel.hpp"
#include "spm/studies/cluster.hpp"
#include "spm/studies/csv_writers.hpp"
#include "spm/studies/evaluate_study.hpp"
#include "spm/studies/finish.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/signals.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;

optim::ProblemSpec problem_base(const StudyConfig& cfg,
                                const std::vector<optim::Variable>& variables,
                                const std::vector<optim::Bound>& constraints,
                                double constraint_tol) {
  optim::ProblemSpec s;
  s.base = cfg.design;
  s.variables = variables;
  s.constraints = constraints;
  s.eval = cfg.eval;
  s.constraint_tol = constraint_tol;
  s.samples = std::make_shared<const std::vector<PoseSample>>(
      sample(*make_trajectory(cfg.trajectory), cfg.trajectory.grid));
  if (cfg.workspace)
    s.orientations = std::make_shared<const std::vector<Eigen::Matrix3d>>(
        workspace_orientations(*cfg.workspace));
  return s;
}

optim::ProblemSpec make_problem(const StudyConfig& cfg) {
  const OptimizeConfig& oc = *cfg.optimize;
  optim::ProblemSpec s = problem_base(cfg, oc.variables, oc.constraints, oc.constraint_tol);
  s.objective = oc.objective;
  s.maximize = oc.maximize;
  return s;
}

json design_block(const StudyConfig& cfg, const std::vector<double>& x) {
  json d = cfg.resolved["design"];
  for (std::size_t j = 0; j < x.size(); ++j)
    set_design_block_key(d, cfg.optimize->variables[j].key, x[j]);
  return d;
}

namespace {

json vars_json(const StudyConfig& cfg, const std::vector<double>& x) {
  json j = json::object();
  for (std::size_t k = 0; k < x.size(); ++k) j[cfg.optimize->variables[k].key] = x[k];
  return j;
}

json point_json(const StudyConfig& cfg, const optim::ProblemSpec& spec, const optim::PointEval& p) {
  json j = {{"design", design_block(cfg, p.x)},
            {"feasible", p.feasible},
            {"follows_trajectory", p.design_feasible},
            {"objective", p.design_feasible ? json(p.objective) : json(nullptr)}};
  if (p.design_feasible) {
    j["metrics"] = metrics_json(p.metrics, p.workspace);
  } else {
    j["metrics"] = nullptr;
    j["infeasible"] = infeasible_json(p.infeasibility);
  }
  json cons = json::array();
  for (std::size_t c = 0; c < spec.constraints.size(); ++c) {
    const optim::Bound& b = spec.constraints[c];
    const double v = p.constraints[c];
    json jc = {{"metric", b.metric}, {"value", std::isfinite(v) ? json(v) : json(nullptr)}};
    if (b.min) jc["min"] = *b.min;
    if (b.max) jc["max"] = *b.max;
    if (std::isfinite(v)) {
      // Margin: relative distance to the nearest bound (negative when violated).
      double margin = std::numeric_limits<double>::infinity();
      if (b.min) margin = std::min(margin, (v - *b.min) / (*b.min != 0 ? std::abs(*b.min) : 1.0));
      if (b.max) margin = std::min(margin, (*b.max - v) / (*b.max != 0 ? std::abs(*b.max) : 1.0));
      jc["margin"] = margin;
      jc["active"] = std::abs(margin) < 1e-3;
    }
    cons.push_back(jc);
  }
  j["constraints"] = cons;
  return j;
}

/// A progress line on a terminal, plain lines otherwise; stops when `done` is set.
class ProgressDisplay {
 public:
  ProgressDisplay(std::ostream& log, optim::Progress& p, int starts, bool maximize, double scale,
                  bool quiet)
      : log_(log),
        p_(p),
        starts_(starts),
        maximize_(maximize),
        scale_(scale),
        tty_(::isatty(STDOUT_FILENO) != 0) {
    if (quiet) return;
    t0_ = std::chrono::steady_clock::now();
    thread_ = std::thread([this] { loop(); });
  }
  ~ProgressDisplay() { stop(); }
  void stop() {
    {
      std::lock_guard<std::mutex> l(m_);
      done_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::string line() const {
    const double best = p_.best_scaled.load();
    char buf[200];
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    std::snprintf(buf, sizeof buf, "  starts %zu/%d, evaluations %zu, best %s, %.1f s",
                  p_.starts_done.load(), starts_, p_.evaluations.load(),
                  std::isfinite(best) ? fmtg((maximize_ ? -best : best) * scale_, 8).c_str()
                                      : "(none feasible yet)",
                  elapsed);
    return buf;
  }
  void loop() {
    std::size_t last_done = 0;
    std::unique_lock<std::mutex> l(m_);
    while (!cv_.wait_for(l, std::chrono::milliseconds(250), [this] { return done_; })) {
      if (tty_) {
        log_ << "\r" << line() << "   " << std::flush;
      } else if (p_.starts_done.load() != last_done) {
        last_done = p_.starts_done.load();
        log_ << line() << "\n" << std::flush;
      }
    }
    if (tty_) log_ << "\r" << line() << "   \n" << std::flush;
  }
  std::ostream& log_;
  optim::Progress& p_;
  int starts_;
  bool maximize_;
  double scale_;
  bool tty_;
  std::chrono::steady_clock::time_point t0_;
  std::thread thread_;
  std::mutex m_;
  std::condition_variable cv_;
  bool done_ = false;
};

json starts_json(const StudyConfig& cfg, const optim::OptimizeResult& r) {
  json starts = json::array();
  for (const auto& s : r.starts) {
    if (s.interrupted) {
      starts.push_back({{"index", s.index},
                        {"seed", s.seed},
                        {"task", s.task},
                        {"interrupted", true},
                        {"evaluations", s.history.size()}});
      continue;
    }
    json js = {{"index", s.index},
               {"task", s.task},
               {"seed", s.seed},
               {"start", vars_json(cfg, s.x_start)},
               {"end", vars_json(cfg, s.x_end)},
               {"status", s.solve.status},
               {"solver", s.solve.used},
               {"success", s.solve.success && !s.failed},
               {"failed", s.failed},
               {"evaluations", s.history.size()},
               {"gradient_evaluations", s.solve.gradient_evals},
               {"seconds", s.solve.seconds},
               {"end_feasible", s.end.feasible},
               {"end_objective", s.end.design_feasible ? json(s.end.objective) : json(nullptr)}};
    if (!s.error.empty()) js["error"] = s.error;
    starts.push_back(js);
  }
  return starts;
}

/// result.json.
json result_json(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                 const optim::OptimizeResult& r, const StoreView& sv, int sig,
                 std::size_t failed_starts) {
  const OptimizeConfig& oc = *cfg.optimize;
  json result = {{"tool", tool_json()},
                 {"seed", oc.seed},
                 {"threads", r.threads},
                 {"wall_time_s", r.seconds},
                 {"evaluations", r.evaluations},
                 {"gradient_evaluations", r.gradient_evaluations},
                 {"formulation", to_string(r.formulation)},
                 {"formulation_note",
                  r.formulation == optim::Formulation::Epigraph
                      ? "gradient-based: max-type metrics in epigraph form, one constraint per "
                        "sample and joint (or leg); smooth metrics as they are"
                      : "derivative-free: the metrics themselves"},
                 {"algorithm", cfg.resolved["study"]["algorithm"]},
                 {"partial", !sv.partial.empty()}};
  if (sig) result["interrupted_by"] = signal_name(sig);
  result.update(store_json(sv));
  result["reference"] = point_json(cfg, spec, r.reference);
  result["best"] = r.found ? point_json(cfg, spec, r.best) : json(nullptr);
  if (r.best_of_failed) {
    result["best_of_failed_starts"] = point_json(cfg, spec, *r.best_of_failed);
    result["best_of_failed_starts"]["start"] = r.best_of_failed_start;
  }
  if (r.found) {
    result["best"]["start"] = r.best_start;
    result["best"]["evaluation"] = r.best_eval;
    if (r.reference.feasible && r.reference.objective != 0)
      result["improvement_relative"] = (oc.maximize ? r.best.objective - r.reference.objective
                                                    : r.reference.objective - r.best.objective) /
                                       std::abs(r.reference.objective);
  }
  result["starts"] = starts_json(cfg, r);
  result["failed_starts"] = failed_starts;
  result["warnings"] = warnings_json(cfg);
  result["config"] = cfg.resolved;
  return result;
}

/// The terminal's account: evaluations, failed starts (the first few), the design block's and
/// the best objective.
void print_summary(std::ostream& log, const StudyConfig& cfg, const optim::ProblemSpec& spec,
                   const optim::OptimizeResult& r, const json& result, std::size_t failed_starts,
                   std::size_t faults) {
  const OptimizeConfig& oc = *cfg.optimize;
  log << "  " << plural(r.evaluations, "evaluation") << " in " << fmtg(r.seconds, 4) << " s on "
      << plural(static_cast<std::size_t>(r.threads), "thread") << " (" << to_string(r.formulation)
      << " formulation); " << plural(r.starts.size(), "start") << ", " << failed_starts
      << " failed";
  if (faults) log << "; " << faults << " of the evaluations are faults";
  log << "\n";
  // Each failed start and why (the first few; result.json has them all).
  std::size_t shown = 0;
  for (const auto& s : r.starts) {
    if (!s.failed || s.interrupted) continue;
    if (++shown > 5) {
      log << "    ... " << failed_starts - 5 << " more in result.json\n";
      break;
    }
    log << "    start " << s.index << " FAILED (" << s.solve.status << "): " << s.error << "\n";
  }
  log << "  design block: " << oc.objective << " = "
      << (r.reference.design_feasible ? fmtg(r.reference.objective, 8) : std::string("infeasible"))
      << (r.reference.feasible ? "" : " (violates the constraints)") << "\n";
  if (!r.found && r.best_of_failed)
    log << "  WARNING: only starts whose solver failed found feasible designs; the best of them "
           "is in result.json as best_of_failed_starts, not as the best\n";
  if (r.found) {
    log << "  best (start " << r.best_start << "): " << oc.objective << " = "
        << fmtg(r.best.objective, 8);
    if (result.contains("improvement_relative"))
      log << " (" << fmtg(100 * result["improvement_relative"].get<double>(), 4) << "% better)";
    log << "\n   ";
    for (std::size_t j = 0; j < r.best.x.size(); ++j)
      log << " " << spec.variables[j].key << " = " << fmtg(r.best.x[j], 8);
    log << "\n";
  } else {
    log << "  no feasible design found\n";
  }
}

/// Runs the starts `idx` of `runner` (several at once on `threads` unless it solves one at a
/// time: Ipopt); a start stopped by a stop request is left unfinished.
void run_starts(optim::StartRunner& runner, const std::vector<std::size_t>& todo,
                const cluster::Indices& idx, int threads) {
  auto one = [&](std::size_t j) {
    try {
      runner.run(todo[static_cast<std::size_t>(idx[j])]);
    } catch (const optim::Interrupted&) {
    }
  };
  par::in_arena(threads, [&] {
    if (runner.one_at_a_time())
      for (std::size_t j = 0; j < idx.size(); ++j) one(j);
    else
      par::for_each(idx.size(), one);
  });
}

/// An optimize study's unfinished starts over the MPI ranks (rank 0 among them), handed out a
/// chunk at a time as ranks finish: as many starts as a rank has threads, or one Ipopt start
/// (one Ipopt solve at a time in a process, its evaluations in parallel). Each rank runs its
/// starts against a journal of its own and sends what they wrote; rank 0 writes it into the
/// store, from which optimize() then takes every start.
optim::StartFarm starts_on_ranks(const optim::ProblemSpec& spec, const OptimizeConfig& oc,
                                 const optim::MultiStartOptions& ms, const optim::RunContext& run,
                                 StudyStore& store, int threads) {
  return [&spec, &oc, ms, run, &store, threads](const std::vector<std::size_t>& todo,
                                                const optim::PointEval& reference) {
    cluster::Writer w;
    w.put_vector(todo);
    cluster::order_farm(cluster::kFarmStarts, w.b);
    // Rank 0's own starts record into the store directly (the reference as optimize() has it).
    optim::StartRunner mine(spec, oc.solver, ms, run, &reference);
    const std::size_t chunk =
        mine.one_at_a_time() ? 1 : static_cast<std::size_t>(std::max(1, threads));
    cluster::farm_tasks(
        cluster::in_chunks(todo.size(), chunk),
        [&](const cluster::Indices& idx) {
          run_starts(mine, todo, idx, threads);
          return cluster::Bytes{};
        },
        [&](const cluster::Indices&, const cluster::Bytes& b) {
          if (b.empty()) return;  // rank 0's own
          const optim::JournalWrites writes = cluster::unpack_writes(b);
          writes.write_to(store);
          if (run.progress) {  // the display follows the other ranks' starts too
            run.progress->evaluations += writes.evaluations.size();
            run.progress->starts_done += writes.finished.size();
          }
        },
        [&] { return store.stop_requested(); }, 1);
    if (run.progress) {  // optimize() counts every start again as it takes it from the store
      run.progress->evaluations = 0;
      run.progress->starts_done = 0;
    }
  };
}

}  // namespace

OptimizeWorker::OptimizeWorker(const StudyConfig& cfg, int threads)
    : cfg_(cfg), spec_(make_problem(cfg)), threads_(threads) {}

void OptimizeWorker::serve(const std::vector<char>& payload) const {
  const OptimizeConfig& oc = *cfg_.optimize;
  cluster::Reader r{payload};
  std::vector<std::size_t> todo;
  r.get_vector(todo);
  cluster::WorkerStop stop;
  optim::CapturingJournal capture(&stop);
  optim::MultiStartOptions ms;
  ms.starts = oc.starts;
  ms.seed = oc.seed;
  ms.threads = threads_;
  optim::StartRunner runner(spec_, oc.solver, ms, optim::RunContext::recording_to(capture));
  for (std::size_t s : todo)
    if (s >= runner.starts()) throw std::runtime_error("MPI: an order names no start of the study");
  cluster::serve_tasks([&](const cluster::Indices& idx) {
    run_starts(runner, todo, idx, threads_);
    return cluster::pack_writes(capture.take());
  });
}

int run_optimize_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                       std::ostream& log) {
  const OptimizeConfig& oc = *cfg.optimize;
  optim::ProblemSpec spec = make_problem(cfg);
  optim::RunContext run = optim::RunContext::recording_to(store);
  const int threads = opts.threads >= 0 ? opts.threads : cfg.threads;
  optim::Progress progress;
  optim::MultiStartOptions ms;
  ms.starts = oc.starts;
  ms.seed = oc.seed;
  ms.threads = threads;
  run.progress = &progress;
  if (!opts.quiet)
    log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (optimize "
        << (oc.maximize ? "max " : "min ") << oc.objective << ", " << oc.solver.algorithm << ", "
        << plural(static_cast<std::size_t>(oc.starts), "start") << " of at most "
        << plural(static_cast<std::size_t>(oc.solver.max_evals), "evaluation") << ")\n";
  const optim::PointEval ref = optim::evaluate_point(spec, spec.start());
  const double scale = ref.design_feasible && std::isfinite(ref.objective) && ref.objective != 0
                           ? std::abs(ref.objective)
                           : 1.0;
  optim::OptimizeResult r;
  {
    ProgressDisplay display(log, progress, oc.starts, oc.maximize, scale, opts.quiet);
    optim::StartFarm farm;
    if (cluster::size() > 1) farm = starts_on_ranks(spec, oc, ms, run, store, threads);
    r = optim::optimize(spec, oc.solver, ms, run, farm);
  }
  StudyEnd end;
  end.signal = r.interrupted ? stop_signal() : 0;
  std::size_t finished = 0;
  for (const auto& s : r.starts) finished += s.interrupted ? 0 : 1;
  if (end.signal)
    end.partial = stopped_by(end.signal) + ": " + std::to_string(finished) + " of " +
                  std::to_string(r.starts.size()) +
                  " starts finished; the best design and the tables cover those only.";
  const StoreView sv = store_view(store, end.partial);
  std::size_t faults = 0, failed_starts = 0;
  for (const auto& s : r.starts) {
    failed_starts += s.failed && !s.interrupted ? 1 : 0;
    for (const auto& p : s.history) faults += p.fault.empty() ? 0 : 1;
  }
  const json result = result_json(cfg, spec, r, sv, end.signal, failed_starts);
  // The best design beside the design block's, for the report.
  const EvaluateResult ref_eval = evaluate_design(cfg, cfg.design, false);
  DesignParams best_design = cfg.design;
  if (r.found)
    for (std::size_t j = 0; j < r.best.x.size(); ++j)
      set_design_key(best_design, spec.variables[j].key, r.best.x[j]);
  const EvaluateResult best_eval = evaluate_design(cfg, best_design, false);
  end.files = {{"history.csv", history_csv(spec, r)},
               {"result.json", result.dump(2) + "\n"},
               {"report.html", optimize_report(cfg, spec, r, ref_eval, best_eval, sv)}};
  end.resumed_line = true;
  end.resumed_more = ", " + std::to_string(r.resumed_starts) + " finished starts skipped";
  end.summary = [&](std::ostream& os) {
    print_summary(os, cfg, spec, r, result, failed_starts, faults);
  };
  return finish_study(store, opts, end, log);
}

}  // namespace spm::studies
