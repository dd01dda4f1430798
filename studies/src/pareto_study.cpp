#include "spm/studies/pareto_study.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <ostream>

#include "spm/optim/design_pareto.hpp"
#include "spm/optim/parallel.hpp"
#include "spm/optim/pareto.hpp"
#include "spm/optim/pareto_methods.hpp"
#include "spm/studies/cluster.hpp"
#include "spm/studies/csv_writers.hpp"
#include "spm/studies/finish.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/signals.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;
optim::ObjectiveVector natural_units(const std::vector<optim::ObjectiveSpec>& objectives,
                                     const optim::ObjectiveVector& f) {
  optim::ObjectiveVector v = f;
  for (std::size_t i = 0; i < objectives.size(); ++i) v[i] = objectives[i].maximize ? -f[i] : f[i];
  return v;
}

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
  /// The largest gap of its front in normalized objectives (indices into `front`), if any.
  std::optional<optim::FrontGap> gap;
  /// The merged-front points it misses (indices into the merged front), see kHoleThreshold.
  optim::FrontHoles holes;
};

/// A method misses a stretch of the front when a merged-front point lies farther than this from
/// every point of the method's front, in objectives normalized by the front's range (ideal to
/// nadir): a stretch wider than 10% of the range. Closer, the method's own points still show the
/// trade-off there (its largest gap tells finer unevenness); farther, only other methods do.
constexpr double kHoleThreshold = 0.1;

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

/// The model part of the points `idx` of `xs`, in parallel on `threads`.
std::vector<optim::PointEval> model_points(const optim::ProblemSpec& spec,
                                           const std::vector<std::vector<double>>& xs,
                                           const cluster::Indices& idx, int threads) {
  std::vector<optim::PointEval> out(idx.size());
  par::in_arena(threads, [&] {
    par::for_each(idx.size(), [&](std::size_t j) {
      out[j] = optim::model_point(spec, xs[static_cast<std::size_t>(idx[j])]);
    });
  });
  return out;
}

/// A batch of design points over the MPI ranks (rank 0 among them): the points go out with
/// the order, chunks of them are handed out as ranks finish (about four per rank: a
/// population is small), and the results come back in the batch's order. The model part only
/// (it does not depend on the bounds): rank 0 finishes and records each point.
optim::DesignMultiObjective::ModelBatch batch_on_ranks(const optim::ProblemSpec& spec,
                                                       int threads) {
  return [&spec, threads](const std::vector<std::vector<double>>& xs) {
    std::vector<double> flat;
    for (const auto& x : xs) flat.insert(flat.end(), x.begin(), x.end());
    cluster::Writer w;
    w.put_vector(flat);
    cluster::order_farm(cluster::kFarmDesignPoints, w.b);
    std::vector<optim::PointEval> out(xs.size());
    const std::size_t chunk =
        std::max<std::size_t>(1, xs.size() / (4 * static_cast<std::size_t>(cluster::size())));
    cluster::farm(
        cluster::in_chunks(xs.size(), chunk),
        [&](const cluster::Indices& idx) { return model_points(spec, xs, idx, threads); },
        [&](std::uint64_t i, optim::PointEval&& p) {
          p.x = xs[static_cast<std::size_t>(i)];
          out[static_cast<std::size_t>(i)] = std::move(p);
        },
        [] { return false; });  // a batch is finished: a stop is seen before the next
    return out;
  };
}

void put_scalarization(cluster::Writer& w, const optim::Scalarization& s) {
  w.put_vector(s.weights);
  w.put(static_cast<std::uint64_t>(s.rows.size()));
  for (const auto& [a, b] : s.rows) {
    w.put_vector(a);
    w.put(b);
  }
  w.put_vector(s.shift);
  w.put_vector(s.scale);
  w.put_vector(s.label);
  w.put(s.initial_step);
  w.put(static_cast<std::int32_t>(s.max_evals));
}

optim::Scalarization get_scalarization(cluster::Reader& r) {
  optim::Scalarization s;
  r.get_vector(s.weights);
  const auto rows = r.get<std::uint64_t>();
  for (std::uint64_t k = 0; k < rows; ++k) {
    optim::ObjectiveVector a;
    r.get_vector(a);
    s.rows.emplace_back(std::move(a), r.get<double>());
  }
  r.get_vector(s.shift);
  r.get_vector(s.scale);
  r.get_vector(s.label);
  s.initial_step = r.get<double>();
  s.max_evals = r.get<std::int32_t>();
  return s;
}

/// Which problem a kFarmSubproblems order's subproblems belong to, and the subproblems.
struct SubproblemOrder {
  bool without = false;      ///< study.compare_without's problem, else the study's own
  std::uint64_t method = 0;  ///< index into the config's methods
  std::string prefix;        ///< the method's task prefix (RunContext::task_prefix)
  std::vector<optim::SolveTask> tasks;
};

cluster::Bytes pack_order(const SubproblemOrder& o) {
  cluster::Writer w;
  w.put(static_cast<std::uint8_t>(o.without));
  w.put(o.method);
  w.put_vector(o.prefix);
  w.put(static_cast<std::uint64_t>(o.tasks.size()));
  for (const auto& t : o.tasks) {
    put_scalarization(w, t.s);
    w.put_vector(t.start);
    w.put(static_cast<std::int32_t>(t.extra_starts));
    w.put(t.seed);
  }
  return std::move(w.b);
}

SubproblemOrder unpack_order(const cluster::Bytes& b) {
  cluster::Reader r{b};
  SubproblemOrder o;
  o.without = r.get<std::uint8_t>() != 0;
  o.method = r.get<std::uint64_t>();
  r.get_vector(o.prefix);
  const auto n = r.get<std::uint64_t>();
  for (std::uint64_t k = 0; k < n; ++k) {
    optim::SolveTask t;
    t.s = get_scalarization(r);
    r.get_vector(t.start);
    t.extra_starts = r.get<std::int32_t>();
    t.seed = r.get<std::uint64_t>();
    o.tasks.push_back(std::move(t));
  }
  return o;
}

/// Solves the subproblems `idx` of `tasks` with `problem` (several at once on its threads when
/// it allows, else one after another: one Ipopt solve at a time in a process); a subproblem
/// stopped by a stop request is left unfinished.
void solve_chunk(optim::DesignMultiObjective& problem, const std::vector<optim::SolveTask>& tasks,
                 const cluster::Indices& idx, int threads) {
  auto one = [&](std::size_t j) {
    const optim::SolveTask& t = tasks[static_cast<std::size_t>(idx[j])];
    try {
      problem.solve(t.s, t.start, t.extra_starts, t.seed);
    } catch (const optim::Interrupted&) {
    }
  };
  par::in_arena(threads, [&] {
    if (problem.concurrent())
      par::for_each(idx.size(), one);
    else
      for (std::size_t j = 0; j < idx.size(); ++j) one(j);
  });
}

/// A batch of Pareto subproblems over the MPI ranks (rank 0 among them), handed out one chunk
/// at a time (as many as a rank has threads, one for Ipopt): each rank solves its subproblems
/// against a journal of its own and sends what they wrote, which rank 0 writes into the study's
/// journal; the method then takes them from there (the same candidates as solved in one
/// process).
optim::DesignMultiObjective::SolveFarm subproblems_on_ranks(const ParetoConfig& pc,
                                                            const ParetoMethodConfig& mc,
                                                            const SubproblemOrder& which,
                                                            const optim::ProblemSpec& spec,
                                                            optim::Journal& journal, int threads) {
  return [&pc, &mc, which, &spec, &journal, threads](const std::vector<optim::SolveTask>& tasks,
                                                     const std::vector<std::size_t>& todo,
                                                     const std::function<void()>& solved) {
    SubproblemOrder o = which;
    for (std::size_t k : todo) o.tasks.push_back(tasks[k]);
    cluster::order_farm(cluster::kFarmSubproblems, pack_order(o));
    optim::RunContext run = optim::RunContext::recording_to(journal);
    run.task_prefix = o.prefix;
    optim::DesignMultiObjective mine(spec, pc.objectives, mc.algorithm.solver, threads, run);
    const std::size_t chunk =
        mine.concurrent() ? static_cast<std::size_t>(std::max(1, threads)) : 1;
    cluster::farm_tasks(
        cluster::in_chunks(o.tasks.size(), chunk),
        [&](const cluster::Indices& idx) {
          solve_chunk(mine, o.tasks, idx, threads);  // into the study's journal directly
          return cluster::Bytes{};
        },
        [&](const cluster::Indices& idx, const cluster::Bytes& b) {
          if (!b.empty()) cluster::unpack_writes(b).write_to(journal);
          if (solved)
            for (std::size_t j = 0; j < idx.size(); ++j) solved();
        },
        [&] { return journal.stop_requested(); }, 1);
  };
}

/// Runs one method of the config (its tasks under "<prefix>method <index> <name>/"); false when
/// the study was stopped during it.
bool run_method(const ParetoConfig& pc, const ParetoMethodConfig& mc, std::size_t index,
                const optim::ProblemSpec& spec, optim::Journal& journal, int threads,
                const RunOptions& opts, std::ostream& log, MethodOutcome& o,
                const std::string& prefix = "") {
  o.name = mc.name == "nsga2" ? mc.name : mc.name + " (" + mc.algorithm.solver.algorithm + ")";
  const auto tm = std::chrono::steady_clock::now();
  const optim::RunContext run = optim::RunContext::recording_to(journal).nested(
      prefix + "method " + std::to_string(index) + " " + mc.name + "/");
  try {
    optim::DesignMultiObjective problem(spec, pc.objectives, mc.algorithm.solver, threads, run);
    if (cluster::size() > 1) {
      problem.set_model_batch(batch_on_ranks(spec, threads));
      SubproblemOrder which;
      which.without = !prefix.empty();
      which.method = index;
      which.prefix = run.task_prefix;
      problem.set_solve_farm(subproblems_on_ranks(pc, mc, which, spec, journal, threads));
    }
    optim::ParetoOptions po;
    po.method = mc.name;
    po.points = mc.points;
    po.starts_per_point = mc.starts_per_point;
    po.seed = mc.seed;
    po.threads = threads;
    po.generations = mc.generations;
    po.evaluations = mc.evaluations;
    po.round = mc.round;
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
    return false;
  } catch (const optim::JournalError&) {
    throw;  // the store failed: fatal, not a method's error
  } catch (const std::exception& e) {
    o.error = e.what();
  }
  if (o.run.seconds == 0)
    o.run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tm).count();
  const std::size_t m = pc.objectives.size();
  std::vector<optim::ObjectiveVector> f;
  for (const auto& c : o.run.candidates)
    f.push_back(c.feasible ? c.f
                           : optim::ObjectiveVector(m, std::numeric_limits<double>::quiet_NaN()));
  o.front = optim::non_dominated(f);
  for (const auto& c : o.run.candidates) o.faults += c.fault ? 1 : 0;
  o.warning = method_warning(o);
  return true;
}

void print_method(std::ostream& log, const MethodOutcome& r) {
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

/// The merged front and what is measured against it.
struct MergedFront {
  std::vector<FrontPoint> front;  ///< re-evaluated, sorted by objectives
  optim::ObjectiveVector ref;     ///< reference point, minimized coordinates (empty: none)
  double hv_merged = 0;
  /// study.reference_front's hypervolume against ref (0: no reference front).
  double hv_reference = 0;
  std::string ref_source;  ///< where ref comes from
  /// Why study.reference_front is not used (made for another problem), or empty.
  std::string ref_warning;
  optim::PointEval base;  ///< the design block's design
  optim::ObjectiveVector base_f;
  std::vector<std::size_t> dominating;  ///< front indices that dominate the design block
  long knee = -1;
  /// The normalization of gaps and holes (minimized coordinates): the ideal and nadir of the
  /// reference front, or else of the merged front; empty when there is neither.
  optim::ObjectiveVector gap_lo, gap_hi;
  std::string gap_normalization;       ///< "reference_front", "merged_front" or empty
  std::optional<optim::FrontGap> gap;  ///< the merged front's largest gap (indices into front)
};

/// Every feasible evaluation of every method, non-dominated, duplicates once; each method's
/// hypervolume and spacing against the same reference point, its largest gap and holes in
/// objectives normalized by the reference front (when it is of this problem: `own_problem`
/// false for the comparison without some bounds) or else by the merged front.
MergedFront merge_fronts(const ParetoConfig& pc, const optim::ProblemSpec& spec,
                         std::vector<MethodOutcome>& outs, const std::string& ref_warning = "",
                         bool own_problem = true) {
  const std::size_t m = pc.objectives.size();
  MergedFront mf;
  mf.ref_warning = ref_warning;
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
  // Reference point (minimized coordinates): the config's, or the reference front's nadir + 10%,
  // or the merged front's.
  std::vector<optim::ObjectiveVector> ref_front;
  for (const auto& p :
       ref_warning.empty() ? pc.reference_front : std::vector<std::vector<double>>{}) {
    optim::ObjectiveVector v(p);
    for (std::size_t i = 0; i < m; ++i)
      if (pc.objectives[i].maximize) v[i] = -v[i];
    ref_front.push_back(v);
  }
  if (pc.reference_point) {
    mf.ref = *pc.reference_point;
    for (std::size_t i = 0; i < m; ++i)
      if (pc.objectives[i].maximize) mf.ref[i] = -mf.ref[i];
    mf.ref_source = "config";
  } else if (!ref_front.empty()) {
    std::vector<optim::ObjectiveVector> nd;
    for (std::size_t i : optim::non_dominated(ref_front)) nd.push_back(ref_front[i]);
    mf.ref = optim::padded_nadir(nd, 0.1);
    mf.ref_source = "nadir of the reference front padded by 10%";
  } else if (!merged_f.empty()) {
    mf.ref = optim::padded_nadir(merged_f, 0.1);
    mf.ref_source = "nadir of the merged front padded by 10%";
  }
  if (!mf.ref.empty()) {
    mf.hv_merged = optim::hypervolume(merged_f, mf.ref);
    if (!ref_front.empty()) mf.hv_reference = optim::hypervolume(ref_front, mf.ref);
    for (auto& o : outs) {
      std::vector<optim::ObjectiveVector> fr;
      for (std::size_t i : o.front) fr.push_back(o.run.candidates[i].f);
      o.hypervolume = optim::hypervolume(fr, mf.ref);
      o.spacing = optim::spacing(fr);
    }
  }
  // Front designs, re-evaluated for every metric; the baseline (the design block) and the knee.
  for (std::size_t i : merged) {
    const auto [k, c] = where[i];
    mf.front.push_back({k, c, optim::evaluate_point(spec, outs[k].run.candidates[c].x)});
  }
  std::sort(mf.front.begin(), mf.front.end(), [&](const FrontPoint& a, const FrontPoint& b) {
    return outs[a.method].run.candidates[a.cand].f < outs[b.method].run.candidates[b.cand].f;
  });
  mf.base = optim::evaluate_point(spec, spec.start());
  optim::DesignMultiObjective view(spec, pc.objectives, optim::SolverOptions{}, 1);
  mf.base_f = view.objective_vector(mf.base);
  std::vector<optim::ObjectiveVector> sorted_f;
  for (std::size_t k = 0; k < mf.front.size(); ++k) {
    sorted_f.push_back(outs[mf.front[k].method].run.candidates[mf.front[k].cand].f);
    if (mf.base.design_feasible && optim::dominates(sorted_f.back(), mf.base_f))
      mf.dominating.push_back(k);
  }
  mf.knee =
      sorted_f.size() >= 2 ? static_cast<long>(optim::knee(sorted_f)) : (sorted_f.empty() ? -1 : 0);
  // How well the fronts are filled, all in one normalization.
  std::vector<optim::ObjectiveVector> ref_nd;
  if (own_problem)
    for (std::size_t i : optim::non_dominated(ref_front)) ref_nd.push_back(ref_front[i]);
  if (!ref_nd.empty()) {
    optim::ideal_nadir(ref_nd, mf.gap_lo, mf.gap_hi);
    mf.gap_normalization = "reference_front";
  } else if (!sorted_f.empty()) {
    optim::ideal_nadir(sorted_f, mf.gap_lo, mf.gap_hi);
    mf.gap_normalization = "merged_front";
  }
  if (!mf.gap_lo.empty()) {
    mf.gap = optim::largest_gap(sorted_f, mf.gap_lo, mf.gap_hi);
    for (auto& o : outs) {
      std::vector<optim::ObjectiveVector> fr;
      for (std::size_t i : o.front) fr.push_back(o.run.candidates[i].f);
      o.gap = optim::largest_gap(fr, mf.gap_lo, mf.gap_hi);
      o.holes = optim::front_holes(fr, sorted_f, mf.gap_lo, mf.gap_hi, kHoleThreshold);
    }
  }
  return mf;
}

/// The objective-space range of a method's holes, natural units: per objective (min, max).
std::vector<std::pair<double, double>> holes_range(const ParetoConfig& pc,
                                                   const optim::FrontHoles& h) {
  std::vector<std::pair<double, double>> r;
  if (h.count == 0) return r;
  const optim::ObjectiveVector a = natural_units(pc.objectives, h.lo),
                               b = natural_units(pc.objectives, h.hi);
  for (std::size_t i = 0; i < a.size(); ++i)
    r.push_back({std::min(a[i], b[i]), std::max(a[i], b[i])});
  return r;
}

/// The terminal's and front.json's words for a method's holes (empty: none).
std::string holes_warning(const ParetoConfig& pc, const MethodOutcome& o, std::size_t merged) {
  if (o.holes.count == 0) return "";
  std::string w = "its front misses " + std::to_string(o.holes.count) + " of the " +
                  std::to_string(merged) + " merged-front points, with ";
  const auto r = holes_range(pc, o.holes);
  for (std::size_t i = 0; i < r.size(); ++i)
    w += std::string(i ? (i + 1 == r.size() ? " and " : ", ") : "") + pc.objectives[i].metric +
         " between " + fmtg(r[i].first, 6) + " and " + fmtg(r[i].second, 6);
  w += std::isfinite(o.holes.largest_distance)
           ? " (up to " + fmtg(o.holes.largest_distance, 3) +
                 " from its nearest point in normalized objectives)"
           : std::string(" (it has no front)");
  return w + ": other methods fill them";
}

const optim::Candidate& candidate(const std::vector<MethodOutcome>& outs, const FrontPoint& p) {
  return outs[p.method].run.candidates[p.cand];
}

/// The merged front's points (minimized coordinates), in its order.
std::vector<optim::ObjectiveVector> front_f(const std::vector<MethodOutcome>& outs,
                                            const MergedFront& mf) {
  std::vector<optim::ObjectiveVector> f;
  for (const FrontPoint& p : mf.front) f.push_back(outs[p.method].run.candidates[p.cand].f);
  return f;
}

/// Each front design as a design block: the fixed keys from the config's, the free ones from x.
std::vector<json> front_designs(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                                const MergedFront& mf) {
  std::vector<json> designs;
  for (const FrontPoint& p : mf.front) {
    json d = cfg.resolved["design"];
    for (std::size_t j = 0; j < spec.variables.size(); ++j)
      set_design_block_key(d, spec.variables[j].key, p.eval.x[j]);
    designs.push_back(d);
  }
  return designs;
}

/// hv_share in front.json: null where there is no share, or where the method's front is not to
/// be trusted (`warning`).
json share_json(double hv, double whole, const std::string& warning = "") {
  const std::optional<double> s = hv_share(hv, whole);
  return s && warning.empty() ? json(*s) : json(nullptr);
}

/// A number, or null where it is not finite.
json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// A front's largest gap (a number, or null) and the two points it lies between (natural
/// units, or null); `f` the front's points (minimized coordinates).
std::pair<json, json> gap_json(const ParetoConfig& pc, const std::optional<optim::FrontGap>& g,
                               const std::vector<optim::ObjectiveVector>& f) {
  if (!g || !std::isfinite(g->distance)) return {json(nullptr), json(nullptr)};
  auto natural = [&](const optim::ObjectiveVector& v) {
    json a = json::array();
    for (double x : natural_units(pc.objectives, v)) a.push_back(finite_or_null(x));
    return a;
  };
  return {json(g->distance), json::array({natural(f[g->a]), natural(f[g->b])})};
}

json methods_json(const ParetoConfig& pc, const std::vector<MethodOutcome>& outs,
                  std::size_t merged_points, double hv_merged, double hv_reference = 0) {
  json jmethods = json::array();
  for (const auto& o : outs) {
    std::vector<optim::ObjectiveVector> fr;
    for (std::size_t i : o.front) fr.push_back(o.run.candidates[i].f);
    const auto [gap, between] = gap_json(pc, o.gap, fr);
    json holes = nullptr;
    if (o.holes.count > 0) {
      json range = json::array();
      for (const auto& [a, b] : holes_range(pc, o.holes))
        range.push_back({finite_or_null(a), finite_or_null(b)});
      holes = {{"count", o.holes.count},
               {"largest_distance", finite_or_null(o.holes.largest_distance)},
               {"range", range},
               {"warning", holes_warning(pc, o, merged_points)}};
    }
    jmethods.push_back(
        {{"method", o.name},
         {"evaluations", o.run.candidates.size()},
         {"gradient_evaluations", o.run.gradient_evaluations},
         {"unrecorded_evaluations", o.run.unrecorded_evaluations},
         {"evaluation_cost", optim::evaluation_cost(o.run)},
         {"holes_skipped", o.run.holes_skipped},
         {"subproblems", o.run.subproblems},
         {"front_points", o.front.size()},
         {"hypervolume", o.hypervolume},
         {"hypervolume_ratio_to_merged", share_json(o.hypervolume, hv_merged, o.warning)},
         {"hypervolume_share_of_reference", share_json(o.hypervolume, hv_reference, o.warning)},
         {"faults", o.faults},
         {"solver_runs", o.solver_runs},
         {"failed_solver_runs", o.failed_runs},
         {"anchor_starts", o.run.anchor_starts > 0 ? json(o.run.anchor_starts) : json(nullptr)},
         {"warning", o.warning.empty() ? json(nullptr) : json(o.warning)},
         {"spacing", o.spacing},
         {"largest_gap", gap},
         {"largest_gap_between", between},
         {"holes", holes},
         {"seconds", o.run.seconds},
         {"error", o.error.empty() ? json(nullptr) : json(o.error)}});
  }
  return jmethods;
}

/// front.json.
json front_json(const StudyConfig& cfg, const std::vector<MethodOutcome>& outs,
                const MergedFront& mf, const std::vector<json>& designs, const StoreView& sv,
                double seconds, int sig) {
  const ParetoConfig& pc = *cfg.pareto;
  auto natural = [&](const optim::ObjectiveVector& f) { return natural_units(pc.objectives, f); };
  const auto [merged_gap, merged_between] = gap_json(pc, mf.gap, front_f(outs, mf));
  json jfront = json::array();
  for (std::size_t k = 0; k < mf.front.size(); ++k) {
    const FrontPoint& p = mf.front[k];
    const auto& cand = candidate(outs, p);
    jfront.push_back({{"design", designs[k]},
                      {"objectives", natural(cand.f)},
                      {"metrics", metrics_json(p.eval.metrics, p.eval.workspace)},
                      {"method", outs[p.method].name},
                      {"subproblem", cand.subproblem >= 0 ? json(cand.subproblem) : json(nullptr)},
                      {"dominates_baseline", std::find(mf.dominating.begin(), mf.dominating.end(),
                                                       k) != mf.dominating.end()},
                      {"knee", static_cast<long>(k) == mf.knee}});
  }
  json jf = {
      {"tool", tool_json()},
      {"objectives", cfg.resolved["study"]["objectives"]},
      {"reference_point", mf.ref.empty() ? json(nullptr) : json(natural(mf.ref))},
      {"reference_point_source", mf.ref_source.empty() ? json(nullptr) : json(mf.ref_source)},
      {"problem_hash", problem_hash(cfg)},
      {"hypervolume_merged", mf.hv_merged},
      {"reference_front",
       pc.reference_front.empty()
           ? json(nullptr)
           : json{{"file", pc.reference_front_file},
                  {"problem_hash",
                   pc.reference_front_hash.empty() ? json(nullptr) : json(pc.reference_front_hash)},
                  {"warning", mf.ref_warning.empty() ? json(nullptr) : json(mf.ref_warning)},
                  {"points", pc.reference_front.size()},
                  {"hypervolume", mf.hv_reference},
                  {"merged_share", share_json(mf.hv_merged, mf.hv_reference)}}},
      {"methods", methods_json(pc, outs, mf.front.size(), mf.hv_merged, mf.hv_reference)},
      {"gap_normalization",
       mf.gap_normalization.empty() ? json(nullptr) : json(mf.gap_normalization)},
      {"hole_threshold", kHoleThreshold},
      {"merged_largest_gap", merged_gap},
      {"merged_largest_gap_between", merged_between},
      {"front", jfront},
      {"baseline",
       {{"design", cfg.resolved["design"]},
        {"objectives", mf.base.design_feasible ? json(natural(mf.base_f)) : json(nullptr)},
        {"dominated_by", mf.dominating}}},
      {"knee", mf.knee},
      {"wall_time_s", seconds},
      {"partial", !sv.partial.empty()},
      {"warnings", warnings_json(cfg)},
      {"config", cfg.resolved}};
  if (sig) jf["interrupted_by"] = signal_name(sig);
  jf.update(store_json(sv));
  return jf;
}

ParetoMethodView method_view(const ParetoConfig& pc, const MethodOutcome& o, double hv_merged,
                             double hv_reference) {
  ParetoMethodView v;
  v.name = o.name;
  v.error = o.error;
  v.evaluations = o.run.candidates.size();
  v.hypervolume = o.hypervolume;
  v.ratio = hv_share(o.hypervolume, hv_merged).value_or(0.0);
  v.reference_share = hv_share(o.hypervolume, hv_reference).value_or(-1.0);
  v.faults = o.faults;
  v.solver_runs = o.solver_runs;
  v.failed_runs = o.failed_runs;
  v.warning = o.warning;
  v.spacing = o.spacing;
  v.largest_gap = o.gap ? o.gap->distance : std::numeric_limits<double>::quiet_NaN();
  v.holes = o.holes.count;
  v.holes_distance = o.holes.largest_distance;
  v.holes_range = holes_range(pc, o.holes);
  v.seconds = o.run.seconds;
  for (std::size_t i : o.front)
    v.front.push_back(natural_units(pc.objectives, o.run.candidates[i].f));
  return v;
}

ParetoFrontView front_view(const ParetoConfig& pc, const std::vector<MethodOutcome>& outs,
                           const MergedFront& mf) {
  auto natural = [&](const optim::ObjectiveVector& f) { return natural_units(pc.objectives, f); };
  ParetoFrontView fv;
  for (const FrontPoint& p : mf.front) {
    fv.points.push_back(natural(candidate(outs, p).f));
    fv.x.push_back(p.eval.x);
    fv.method.push_back(outs[p.method].name);
    fv.clearance_deg.push_back(p.eval.metrics.link_clearance_deg);
  }
  fv.baseline = mf.base.design_feasible ? natural(mf.base_f) : optim::ObjectiveVector{};
  fv.dominating = mf.dominating;
  fv.knee = mf.knee;
  fv.reference = mf.ref.empty() ? optim::ObjectiveVector{} : natural(mf.ref);
  fv.hv_merged = mf.hv_merged;
  fv.hv_reference = mf.hv_reference;
  fv.reference_source = mf.ref_source;
  fv.reference_front_file = pc.reference_front_file;
  fv.reference_front_points = pc.reference_front.size();
  fv.reference_warning = mf.ref_warning;
  fv.largest_gap = mf.gap ? mf.gap->distance : std::numeric_limits<double>::quiet_NaN();
  fv.gap_normalization = mf.gap_normalization;
  fv.hole_threshold = kHoleThreshold;
  return fv;
}

/// study.compare_without: the same methods without the listed bounds, their merged front, and
/// both fronts measured against one reference point.
struct Comparison {
  std::vector<std::string> dropped;  ///< "metric >= a" for each dropped bound
  std::vector<MethodOutcome> outs;
  MergedFront mf;
  std::vector<bool> meets;     ///< each front design of mf meets the dropped bounds
  optim::ObjectiveVector ref;  ///< minimized coordinates (empty: no feasible design anywhere)
  double hv_with = 0, hv_without = 0;
  std::vector<ParetoComparisonView::Level> levels;
  optim::ObjectiveVector best_with, best_without;  ///< natural units
  std::size_t evaluations = 0;
  double seconds = 0;
};

std::string bound_text(const optim::Bound& b) {
  std::string t;
  if (b.min) t += b.metric + " >= " + fmtg(*b.min, 8);
  if (b.max) t += (t.empty() ? b.metric : std::string(" and")) + " <= " + fmtg(*b.max, 8);
  return t;
}

/// The study's problem with the bounds of `pc.compare_without` removed.
optim::ProblemSpec without_dropped(const ParetoConfig& pc, const optim::ProblemSpec& spec,
                                   std::vector<std::string>& dropped) {
  optim::ProblemSpec s = spec;
  s.constraints.clear();
  for (const optim::Bound& b : spec.constraints) {
    if (std::find(pc.compare_without.begin(), pc.compare_without.end(), b.metric) !=
        pc.compare_without.end())
      dropped.push_back(bound_text(b));
    else
      s.constraints.push_back(b);
  }
  return s;
}

/// Both fronts against one reference point (the config's, or the nadir of their union padded by
/// 10%), which designs of the front without the bounds meet them (evaluated in the study's own
/// problem), the best of each objective, and (two objectives) the first objective's best at
/// five levels of the second over the constrained front's range.
void compare_fronts(const ParetoConfig& pc, const optim::ProblemSpec& spec, const MergedFront& mf,
                    const std::vector<MethodOutcome>& outs, Comparison& c) {
  const std::size_t m = pc.objectives.size();
  const auto fw = front_f(outs, mf), fo = front_f(c.outs, c.mf);
  if (pc.reference_point) {
    c.ref = mf.ref;
  } else {
    std::vector<optim::ObjectiveVector> both = fw;
    both.insert(both.end(), fo.begin(), fo.end());
    std::vector<optim::ObjectiveVector> nd;
    for (std::size_t i : optim::non_dominated(both)) nd.push_back(both[i]);
    if (!nd.empty()) c.ref = optim::padded_nadir(nd, 0.1);
  }
  if (!c.ref.empty()) {
    c.hv_with = optim::hypervolume(fw, c.ref);
    c.hv_without = optim::hypervolume(fo, c.ref);
  }
  for (const FrontPoint& p : c.mf.front)
    c.meets.push_back(optim::evaluate_point(spec, p.eval.x).feasible);
  auto natural = [&](const optim::ObjectiveVector& f) { return natural_units(pc.objectives, f); };
  // Minimized coordinates throughout; natural units only for what is shown.
  auto best = [&](const std::vector<optim::ObjectiveVector>& f, std::size_t i) {
    double b = std::numeric_limits<double>::quiet_NaN();
    for (const auto& v : f) b = std::isnan(b) ? v[i] : std::min(b, v[i]);
    return b;
  };
  optim::ObjectiveVector bw(m), bo(m);
  for (std::size_t i = 0; i < m; ++i) {
    bw[i] = best(fw, i);
    bo[i] = best(fo, i);
  }
  c.best_with = natural(bw);
  c.best_without = natural(bo);
  if (m != 2 || fw.empty()) return;
  double lo = fw.front()[1], hi = lo;
  for (const auto& v : fw) {
    lo = std::min(lo, v[1]);
    hi = std::max(hi, v[1]);
  }
  for (int j = 0; j < 5; ++j) {
    // The level in minimized coordinates: designs with f[1] <= L qualify (from the loosest).
    const double L = hi - (hi - lo) * j / 4.0;
    auto at = [&](const std::vector<optim::ObjectiveVector>& f) {
      double b = std::numeric_limits<double>::quiet_NaN();
      for (const auto& v : f)
        if (v[1] <= L) b = std::isnan(b) ? v[0] : std::min(b, v[0]);
      return b;
    };
    const double a = at(fw), b = at(fo);
    const auto sign = [&](std::size_t i, double v) { return pc.objectives[i].maximize ? -v : v; };
    c.levels.push_back({sign(1, L), sign(0, a), sign(0, b)});
  }
}

ParetoComparisonView comparison_view(const ParetoConfig& pc, const Comparison& c) {
  ParetoComparisonView v;
  v.dropped = c.dropped;
  for (const FrontPoint& p : c.mf.front)
    v.points.push_back(natural_units(pc.objectives, c.outs[p.method].run.candidates[p.cand].f));
  v.meets = c.meets;
  v.reference = c.ref.empty() ? std::vector<double>{} : natural_units(pc.objectives, c.ref);
  v.reference_source = pc.reference_point ? "the config's reference point"
                                          : "the nadir of both fronts together, padded by 10%";
  v.hv_with = c.hv_with;
  v.hv_without = c.hv_without;
  v.evaluations = c.evaluations;
  v.seconds = c.seconds;
  v.levels = c.levels;
  v.best_with = c.best_with;
  v.best_without = c.best_without;
  for (const auto& o : c.outs)
    if (!o.warning.empty()) v.warnings.push_back(o.name + ": " + o.warning);
  return v;
}

json comparison_json(const StudyConfig& cfg, const optim::ProblemSpec& spec_without,
                     const Comparison& c) {
  const ParetoConfig& pc = *cfg.pareto;
  auto natural = [&](const optim::ObjectiveVector& f) { return natural_units(pc.objectives, f); };
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json front = json::array();
  const std::vector<json> designs = front_designs(cfg, spec_without, c.mf);
  std::size_t meeting = 0;
  for (std::size_t k = 0; k < c.mf.front.size(); ++k) {
    const FrontPoint& p = c.mf.front[k];
    meeting += c.meets[k] ? 1 : 0;
    front.push_back({{"design", designs[k]},
                     {"objectives", natural(c.outs[p.method].run.candidates[p.cand].f)},
                     {"meets_dropped_constraints", static_cast<bool>(c.meets[k])},
                     {"metrics", metrics_json(p.eval.metrics, p.eval.workspace)},
                     {"method", c.outs[p.method].name}});
  }
  json levels = json::array();
  for (const auto& l : c.levels)
    levels.push_back({{"level", l.level}, {"with", num(l.with)}, {"without", num(l.without)}});
  json jc = {{"dropped", c.dropped},
             {"front_points", c.mf.front.size()},
             {"front_points_meeting_dropped", meeting},
             {"reference_point", c.ref.empty() ? json(nullptr) : json(natural(c.ref))},
             {"reference_point_source",
              pc.reference_point ? "config" : "nadir of both fronts padded by 10%"},
             {"hypervolume_with", c.hv_with},
             {"hypervolume_without", c.hv_without},
             {"hypervolume_ratio_with_to_without",
              c.hv_without > 0 ? json(c.hv_with / c.hv_without) : json(nullptr)},
             {"best_with", json::array()},
             {"best_without", json::array()},
             {"levels", levels},
             {"evaluations", c.evaluations},
             {"seconds", c.seconds},
             {"methods", methods_json(pc, c.outs, c.mf.front.size(), c.mf.hv_merged)},
             // Its methods' gaps and holes: by its own merged front (the reference front is of
             // the problem with the bounds).
             {"gap_normalization",
              c.mf.gap_normalization.empty() ? json(nullptr) : json(c.mf.gap_normalization)},
             {"front", front}};
  for (std::size_t i = 0; i < c.best_with.size(); ++i) {
    jc["best_with"].push_back(num(c.best_with[i]));
    jc["best_without"].push_back(num(c.best_without[i]));
  }
  return jc;
}

void print_comparison(std::ostream& log, const ParetoConfig& pc, const Comparison& c) {
  std::size_t meeting = 0;
  for (bool b : c.meets) meeting += b ? 1 : 0;
  std::string dropped;
  for (const auto& d : c.dropped) dropped += (dropped.empty() ? "" : ", ") + d;
  log << "  without " << dropped << ": " << c.mf.front.size() << " front designs, " << meeting
      << " of them meeting it; hypervolume " << fmtg(c.hv_with, 6) << " with against "
      << fmtg(c.hv_without, 6) << " without ("
      << fmtg(c.hv_without > 0 ? 100 * c.hv_with / c.hv_without : 0, 4) << "%)\n";
  for (const auto& l : c.levels)
    log << "    at " << pc.objectives[1].metric << (pc.objectives[1].maximize ? " >= " : " <= ")
        << fmtg(l.level, 6) << ": best " << pc.objectives[0].metric << " " << fmtg(l.with, 6)
        << " with, " << fmtg(l.without, 6) << " without\n";
}

void print_summary(std::ostream& log, const ParetoConfig& pc,
                   const std::vector<MethodOutcome>& outs, const MergedFront& mf, double seconds) {
  const auto gap_text = [&](const std::optional<optim::FrontGap>& g) {
    return g ? ", largest gap " + fmtg(g->distance, 3) : std::string();
  };
  log << "  merged front: " << mf.front.size() << " designs, hypervolume " << fmtg(mf.hv_merged, 8)
      << " (reference point: " << mf.ref_source << "), " << mf.dominating.size()
      << " dominate the design block" << gap_text(mf.gap)
      << (mf.gap ? " (normalized by the " +
                       std::string(mf.gap_normalization == "reference_front" ? "reference"
                                                                             : "merged") +
                       " front's range)"
                 : std::string())
      << "; " << fmtg(seconds, 4) << " s\n";
  if (!mf.ref_warning.empty()) log << "  WARNING: " << mf.ref_warning << "\n";
  if (mf.hv_reference > 0)
    log << "  reference front (" << pc.reference_front.size() << " points, "
        << pc.reference_front_file << "): hypervolume " << fmtg(mf.hv_reference, 8)
        << "; the merged front reaches "
        << fmtg(100 * hv_share(mf.hv_merged, mf.hv_reference).value_or(0), 5) << "% of it\n";
  for (const auto& o : outs) {
    log << "    " << o.name << ": hypervolume " << fmtg(o.hypervolume, 8);
    if (o.warning.empty())
      log << " = " << fmtg(100 * hv_share(o.hypervolume, mf.hv_merged).value_or(0), 5)
          << "% of the merged front's"
          << (hv_share(o.hypervolume, mf.hv_reference)
                  ? ", " + fmtg(100 * *hv_share(o.hypervolume, mf.hv_reference), 5) +
                        "% of the reference's"
                  : std::string());
    else
      log << " (share not shown: " << o.warning << ")";
    log << ", " << plural(o.run.candidates.size(), "evaluation") << gap_text(o.gap) << "\n";
    if (o.holes.count > 0)
      log << "  WARNING: " << o.name << ": " << holes_warning(pc, o, mf.front.size()) << "\n";
  }
}

}  // namespace

int run_pareto_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                     std::ostream& log) {
  const auto t0 = std::chrono::steady_clock::now();
  const ParetoConfig& pc = *cfg.pareto;
  optim::ProblemSpec spec = problem_base(cfg, pc.variables, pc.constraints, pc.constraint_tol);
  spec.objective = pc.objectives.front().metric;
  const int threads = opts.threads >= 0 ? opts.threads : cfg.threads;
  if (!opts.quiet)
    log << "spmopt " << SPM_VERSION << ": " << cfg.name << " (pareto, " << pc.methods.size()
        << " method(s))\n";
  std::vector<MethodOutcome> outs;
  StudyEnd end;
  for (const ParetoMethodConfig& mc : pc.methods) {
    MethodOutcome o;
    if (!run_method(pc, mc, outs.size(), spec, store, threads, opts, log, o)) {
      end.signal = stop_signal();
      if (!opts.quiet)
        log << "\n  " << o.name << ": interrupted by " << signal_name(end.signal) << "\n";
      break;
    }
    outs.push_back(std::move(o));
    if (!opts.quiet) print_method(log, outs.back());
  }
  if (end.signal)
    end.partial = stopped_by(end.signal) + " during method " + std::to_string(outs.size()) + " (" +
                  pc.methods[outs.size()].name + "): " + std::to_string(outs.size()) + " of " +
                  std::to_string(pc.methods.size()) +
                  " methods finished; the front and the tables cover those only.";
  // study.compare_without: the same methods again without those bounds (tasks under
  // "without <metrics>/"), once the study's own methods are done.
  std::optional<Comparison> cmp;
  optim::ProblemSpec spec_without;
  if (!end.signal && !pc.compare_without.empty()) {
    Comparison c;
    spec_without = without_dropped(pc, spec, c.dropped);
    std::string prefix = "without ", dropped;
    for (std::size_t i = 0; i < pc.compare_without.size(); ++i)
      prefix += (i ? "+" : "") + pc.compare_without[i];
    for (const auto& d : c.dropped) dropped += (dropped.empty() ? "" : ", ") + d;
    if (!opts.quiet) log << "  the same methods without " << dropped << ":\n";
    const auto tc = std::chrono::steady_clock::now();
    for (const ParetoMethodConfig& mc : pc.methods) {
      MethodOutcome o;
      if (!run_method(pc, mc, c.outs.size(), spec_without, store, threads, opts, log, o,
                      prefix + "/")) {
        end.signal = stop_signal();
        if (!opts.quiet)
          log << "\n  " << o.name << ": interrupted by " << signal_name(end.signal) << "\n";
        break;
      }
      c.evaluations += o.run.candidates.size();
      c.outs.push_back(std::move(o));
      if (!opts.quiet) print_method(log, c.outs.back());
    }
    c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
    if (end.signal) {
      end.partial = stopped_by(end.signal) + " during the comparison without " + dropped + " (" +
                    std::to_string(c.outs.size()) + " of " + std::to_string(pc.methods.size()) +
                    " methods finished): the front is complete, the comparison is omitted.";
    } else {
      cmp = std::move(c);
    }
  }
  // A reference front made for another problem measures nothing here.
  std::string ref_warning;
  if (!pc.reference_front_hash.empty() && pc.reference_front_hash != problem_hash(cfg))
    ref_warning = "the reference front " + pc.reference_front_file +
                  " was made for another problem (its problem_hash " + pc.reference_front_hash +
                  ", this study's " + problem_hash(cfg) +
                  "): it gives no reference point and no share of it is shown";
  const MergedFront mf = merge_fronts(pc, spec, outs, ref_warning);
  if (cmp) {
    cmp->mf = merge_fronts(pc, spec_without, cmp->outs, "", false);
    compare_fronts(pc, spec, mf, outs, *cmp);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const StoreView sv = store_view(store, end.partial);
  const std::vector<json> designs = front_designs(cfg, spec, mf);
  std::vector<FrontCsvRow> front_rows;
  for (std::size_t k = 0; k < mf.front.size(); ++k)
    front_rows.push_back({designs[k], &mf.front[k].eval, outs[mf.front[k].method].name,
                          candidate(outs, mf.front[k]).subproblem});
  std::vector<MethodCandidates> evaluations;
  for (const auto& o : outs) evaluations.push_back({o.name, &o.run.candidates});
  json jf = front_json(cfg, outs, mf, designs, sv, seconds, end.signal);
  if (cmp) jf["comparison"] = comparison_json(cfg, spec_without, *cmp);
  ParetoFrontView fv = front_view(pc, outs, mf);
  if (cmp) fv.comparison = comparison_view(pc, *cmp);
  const std::string html = pareto_report(
      cfg, spec, outs.size(),
      [&](std::size_t k) { return method_view(pc, outs[k], mf.hv_merged, mf.hv_reference); }, fv,
      sv);
  end.files = {
      {"front.csv", front_csv(cfg.resolved["design"], spec, front_rows)},
      {"all_evaluations.csv", all_evaluations_csv(spec.variables, pc.objectives, evaluations)},
      {"front.json", jf.dump(2) + "\n"},
      {"report.html", html}};
  end.resumed_line = true;
  end.summary = [&](std::ostream& os) {
    print_summary(os, pc, outs, mf, seconds);
    if (cmp) print_comparison(os, pc, *cmp);
  };
  return finish_study(store, opts, end, log);
}

DesignPointsWorker::DesignPointsWorker(const StudyConfig& cfg, int threads)
    : spec_(problem_base(cfg, cfg.pareto->variables, cfg.pareto->constraints,
                         cfg.pareto->constraint_tol)),
      threads_(threads) {}

void DesignPointsWorker::serve(const std::vector<char>& payload) const {
  cluster::Reader r{payload};
  std::vector<double> flat;
  r.get_vector(flat);
  const std::vector<std::vector<double>> xs = optim::split_points(flat, spec_.variables.size());
  cluster::serve_farm(
      [&](const cluster::Indices& idx) { return model_points(spec_, xs, idx, threads_); });
}

SubproblemWorker::SubproblemWorker(const StudyConfig& cfg, int threads)
    : cfg_(cfg),
      spec_(problem_base(cfg, cfg.pareto->variables, cfg.pareto->constraints,
                         cfg.pareto->constraint_tol)),
      threads_(threads) {
  spec_.objective = cfg.pareto->objectives.front().metric;
  std::vector<std::string> dropped;
  if (!cfg.pareto->compare_without.empty())
    spec_without_ = without_dropped(*cfg.pareto, spec_, dropped);
}

void SubproblemWorker::serve(const std::vector<char>& payload) const {
  const ParetoConfig& pc = *cfg_.pareto;
  const SubproblemOrder o = unpack_order(payload);
  if (o.method >= pc.methods.size() || (o.without && pc.compare_without.empty()))
    throw std::runtime_error("MPI: an order names no problem of the config");
  const ParetoMethodConfig& mc = pc.methods[static_cast<std::size_t>(o.method)];
  cluster::WorkerStop stop;
  optim::CapturingJournal capture(&stop);
  optim::RunContext run = optim::RunContext::recording_to(capture);
  run.task_prefix = o.prefix;
  optim::DesignMultiObjective problem(o.without ? spec_without_ : spec_, pc.objectives,
                                      mc.algorithm.solver, threads_, run);
  cluster::serve_tasks([&](const cluster::Indices& idx) {
    solve_chunk(problem, o.tasks, idx, threads_);
    return cluster::pack_writes(capture.take());
  });
}

}  // namespace spm::studies
