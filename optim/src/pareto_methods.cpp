#include "spm/optim/pareto_methods.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>

#include "pagmo_module.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/optim/parallel.hpp"

namespace spm::optim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

ObjectiveVector unit(int m, int i) {
  ObjectiveVector e(static_cast<std::size_t>(m), 0.0);
  e[static_cast<std::size_t>(i)] = 1.0;
  return e;
}

/// Seconds since t0.
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// NSGA-II through pagmo; the candidates are the journal's when it holds a finished run.
void run_nsga2(MultiObjectiveProblem& p, const ParetoOptions& opts, int threads, ParetoRun& run) {
  if (auto done = p.finished_evaluations()) {
    run.candidates = std::move(*done);
    return;
  }
  std::vector<Candidate> log;
  detail::Nsga2Call call;
  call.lower = p.lower();
  call.upper = p.upper();
  call.objectives = static_cast<std::uint64_t>(p.objectives());
  // NSGA-II needs a population that is a multiple of 4, at least 8.
  call.population = static_cast<unsigned>(nsga2_population(opts.points));
  call.generations = static_cast<unsigned>(opts.generations);
  call.seed = static_cast<unsigned>(opts.seed);
  // The initial population and each generation's offspring as one batch (in parallel), in
  // pagmo's order. Constraints (NSGA-II takes box bounds only) by a death penalty: a point that
  // is infeasible gets every objective 1e10, so any feasible point dominates it.
  call.batch_fitness = [&](const std::vector<double>& dvs) {
    const std::size_t mo = static_cast<std::size_t>(p.objectives());
    std::vector<Candidate> cs = p.evaluate_batch(split_points(dvs, call.lower.size()));
    std::vector<double> f;
    f.reserve(cs.size() * mo);
    for (Candidate& c : cs) {
      bool finite = true;
      for (double v : c.f) finite = finite && std::isfinite(v);
      if (!c.feasible || !finite)
        f.insert(f.end(), mo, 1e10);
      else
        f.insert(f.end(), c.f.begin(), c.f.end());
      log.push_back(std::move(c));
    }
    return f;
  };
  const detail::PagmoApi& pagmo = detail::pagmo_api();
  par::in_arena(threads, [&] { pagmo.nsga2(call); });
  run.candidates = std::move(log);
  p.evaluations_finished();
  // With a journal, the candidates are read back from it, as a resume reads them.
  if (auto stored = p.finished_evaluations()) run.candidates = std::move(*stored);
}

/// The feasible candidate (not from a failed run) meeting s's rows with the least weighted sum
/// of raw objectives; null if none.
const Candidate* best_in(const std::vector<Candidate>& cs, const Scalarization& s, int m) {
  const Candidate* best = nullptr;
  double bv = kInf;
  for (const auto& c : cs) {
    if (!c.feasible || c.from_failed) continue;
    bool rows_ok = true;
    for (const auto& [a, b] : s.rows) {
      double v = 0;
      for (int i = 0; i < m; ++i)
        v += a[static_cast<std::size_t>(i)] * c.f[static_cast<std::size_t>(i)];
      rows_ok = rows_ok && v <= b;
    }
    double v = 0;
    for (int i = 0; i < m; ++i)
      v += s.weights[static_cast<std::size_t>(i)] * c.f[static_cast<std::size_t>(i)];
    if (rows_ok && v < bv) {
      bv = v;
      best = &c;
    }
  }
  return best;
}

/// Per objective: its anchor runs' candidates, the anchor's objectives and design, or why it
/// has none.
struct Anchors {
  explicit Anchors(int m)
      : runs(static_cast<std::size_t>(m)),
        f(static_cast<std::size_t>(m)),
        x(static_cast<std::size_t>(m)),
        error(static_cast<std::size_t>(m)) {}
  std::vector<std::vector<Candidate>> runs;
  std::vector<ObjectiveVector> f;
  std::vector<std::vector<double>> x;
  std::vector<std::string> error;
};

/// Every anchor, lexicographic: each objective minimized alone (raw objectives), then the sum
/// of the others with it held at its minimum; each phase one batch (in parallel when the problem
/// allows). Appended to run in objective order; the first anchor error becomes run.error.
Anchors solve_anchors(MultiObjectiveProblem& p, const ParetoOptions& opts, int m, int anchor_starts,
                      int threads, ParetoRun& run) {
  Anchors an(m);
  const std::size_t mm = static_cast<std::size_t>(m);
  const ObjectiveVector zeros(mm, 0.0), ones(mm, 1.0);
  std::vector<SolveTask> first;
  for (std::size_t i = 0; i < mm; ++i)
    first.push_back({{unit(m, static_cast<int>(i)), {}, zeros, ones, "anchor " + std::to_string(i)},
                     p.start(),
                     anchor_starts - 1,
                     derive_seed(opts.seed, 1000 + i)});
  std::vector<std::vector<Candidate>> cs = p.solve_batch(first, threads);
  std::vector<SolveTask> second;
  std::vector<std::size_t> of;  // the objective of each second solve
  for (std::size_t i = 0; i < mm; ++i) {
    const Candidate* b1 = best_in(cs[i], first[i].s, m);
    if (!b1) {
      an.error[i] = "no feasible design found for the anchor of objective " + std::to_string(i);
      continue;
    }
    const double fi = b1->f[i];
    Scalarization lex{ObjectiveVector(mm, 1.0),
                      {{unit(m, static_cast<int>(i)), fi + 1e-9 * std::max(1.0, std::abs(fi))}},
                      zeros,
                      ones,
                      "anchor " + std::to_string(i) + " lexicographic"};
    lex.weights[i] = 0;
    second.push_back({lex, b1->x, 0, derive_seed(opts.seed, 2000 + i)});
    of.push_back(i);
  }
  std::vector<std::vector<Candidate>> cs2 = p.solve_batch(second, threads);
  for (std::size_t k = 0; k < of.size(); ++k) {
    const std::size_t i = of[k];
    const std::vector<double> x1 = second[k].start;
    cs[i].insert(cs[i].end(), cs2[k].begin(), cs2[k].end());
    const Candidate* b2 = best_in(cs[i], second[k].s, m);
    an.f[i] = b2 ? b2->f : cs[i].front().f;
    an.x[i] = b2 ? b2->x : x1;
  }
  for (std::size_t i = 0; i < mm; ++i) an.runs[i] = std::move(cs[i]);
  for (std::size_t i = 0; i < mm; ++i) {
    if (!an.error[i].empty() && run.error.empty()) run.error = an.error[i];
    run.anchors.push_back(an.x[i]);
    run.candidates.insert(run.candidates.end(), an.runs[i].begin(), an.runs[i].end());
  }
  return an;
}

/// The objectives' scale (nadir - utopia, 1 where zero) and the anchors normalized by it.
struct Normalization {
  ObjectiveVector scale;
  std::vector<ObjectiveVector> mu;
};

/// Sets run's utopia and nadir from the anchors' objectives and normalizes by them.
Normalization normalize(const std::vector<ObjectiveVector>& anchor_f, int m, ParetoRun& run) {
  run.utopia.assign(static_cast<std::size_t>(m), kInf);
  run.nadir.assign(static_cast<std::size_t>(m), -kInf);
  for (const auto& f : anchor_f)
    for (int i = 0; i < m; ++i) {
      run.utopia[static_cast<std::size_t>(i)] =
          std::min(run.utopia[static_cast<std::size_t>(i)], f[static_cast<std::size_t>(i)]);
      run.nadir[static_cast<std::size_t>(i)] =
          std::max(run.nadir[static_cast<std::size_t>(i)], f[static_cast<std::size_t>(i)]);
    }
  Normalization nz;
  nz.scale.resize(static_cast<std::size_t>(m));
  for (int i = 0; i < m; ++i) {
    const double r =
        run.nadir[static_cast<std::size_t>(i)] - run.utopia[static_cast<std::size_t>(i)];
    nz.scale[static_cast<std::size_t>(i)] = r > 0 ? r : 1.0;
  }
  nz.mu.resize(static_cast<std::size_t>(m));  // normalized anchors
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < m; ++k)
      nz.mu[static_cast<std::size_t>(i)].push_back(
          (anchor_f[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] -
           run.utopia[static_cast<std::size_t>(k)]) /
          nz.scale[static_cast<std::size_t>(k)]);
  return nz;
}

/// NNC's rows at lattice point a: on the normal through X = sum a_i mu_i to the hyperplane of
/// the normalized anchors mu.
void add_nnc_rows(Scalarization& s, const ObjectiveVector& a, int m,
                  const std::vector<ObjectiveVector>& mu) {
  ObjectiveVector X(static_cast<std::size_t>(m), 0.0);
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < m; ++k)
      X[static_cast<std::size_t>(k)] +=
          a[static_cast<std::size_t>(i)] *
          mu[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)];
  for (int k = 0; k < m - 1; ++k) {
    ObjectiveVector N(static_cast<std::size_t>(m));
    double b = 0;
    for (int j = 0; j < m; ++j) {
      N[static_cast<std::size_t>(j)] =
          mu[static_cast<std::size_t>(m - 1)][static_cast<std::size_t>(j)] -
          mu[static_cast<std::size_t>(k)][static_cast<std::size_t>(j)];
      b += N[static_cast<std::size_t>(j)] * X[static_cast<std::size_t>(j)];
    }
    s.rows.push_back({N, b});
  }
}

/// Subproblem `index` of the method at lattice point a, in normalized objectives.
Scalarization make_subproblem(const std::string& method, const ObjectiveVector& a, int m,
                              std::size_t index, const ParetoRun& run, const Normalization& nz) {
  Scalarization s;
  s.label = "subproblem " + std::to_string(index);
  s.shift = run.utopia;
  s.scale = nz.scale;
  if (method == "weighted_sum") {
    s.weights = a;
  } else if (method == "epsilon_constraint") {
    // minimize the first objective; the others below a grid level between their extremes.
    s.weights = unit(m, 0);
    for (int k = 1; k < m; ++k) s.rows.push_back({unit(m, k), a[static_cast<std::size_t>(k)]});
  } else {  // nnc: minimize the last normalized objective on the normal through X = sum a_i mu_i
    s.weights = unit(m, m - 1);
    add_nnc_rows(s, a, m, nz.mu);
  }
  return s;
}

/// Warm start: the combination of the anchors' designs nearest this subproblem's part of the
/// front: the lattice weights for NNC and the weighted sum; for the epsilon-constraint the
/// level of f_k near 0 means near anchor k.
std::vector<double> warm_start(const std::string& method, const ObjectiveVector& a, int m,
                               const std::vector<std::vector<double>>& anchors) {
  ObjectiveVector wa = a;
  if (method == "epsilon_constraint") {
    double sum = 0;
    for (int k = 1; k < m; ++k)
      sum += (wa[static_cast<std::size_t>(k)] = 1 - a[static_cast<std::size_t>(k)]);
    wa[0] = std::max(0.0, 1 - sum);
    sum = 0;
    for (double w : wa) sum += w;
    for (double& w : wa) w /= sum;
  }
  std::vector<double> x(anchors[0].size(), 0.0);
  for (int i = 0; i < m; ++i)
    for (std::size_t j = 0; j < x.size(); ++j)
      x[j] += wa[static_cast<std::size_t>(i)] * anchors[static_cast<std::size_t>(i)][j];
  return x;
}

/// Every subproblem from its warm start (in parallel when the problem allows), reporting
/// progress; each candidate is tagged with its subproblem.
std::vector<std::vector<Candidate>> solve_subproblems(MultiObjectiveProblem& p,
                                                      const ParetoOptions& opts,
                                                      const std::vector<Scalarization>& subs,
                                                      const std::vector<std::vector<double>>& warm,
                                                      int threads) {
  std::vector<SolveTask> tasks;
  for (std::size_t k = 0; k < subs.size(); ++k)
    tasks.push_back({subs[k], warm[k], opts.starts_per_point - 1, derive_seed(opts.seed, k)});
  std::atomic<int> done{0};
  std::vector<std::vector<Candidate>> results = p.solve_batch(tasks, threads, [&] {
    const int d = ++done;
    if (opts.progress) opts.progress(d, static_cast<int>(subs.size()));
  });
  for (std::size_t k = 0; k < subs.size(); ++k)
    for (auto& c : results[k]) c.subproblem = static_cast<int>(k);
  return results;
}

/// Appends subproblem s's candidates to run, and as its solution the index of the feasible one
/// (not from a failed run) meeting its rows to 1e-6 with the least scalarized objective, or -1.
void add_subproblem(const Scalarization& s, const std::vector<Candidate>& results, int m,
                    ParetoRun& run) {
  long best = -1;
  double best_v = kInf;
  for (const auto& c : results) {
    if (!c.feasible || c.from_failed) continue;
    ObjectiveVector fn(static_cast<std::size_t>(m));
    for (int i = 0; i < m; ++i)
      fn[static_cast<std::size_t>(i)] =
          (c.f[static_cast<std::size_t>(i)] - s.shift[static_cast<std::size_t>(i)]) /
          s.scale[static_cast<std::size_t>(i)];
    bool rows_ok = true;
    for (const auto& [a, b] : s.rows) {
      double v = 0;
      for (int i = 0; i < m; ++i)
        v += a[static_cast<std::size_t>(i)] * fn[static_cast<std::size_t>(i)];
      rows_ok = rows_ok && v <= b + 1e-6;
    }
    double obj = 0;
    for (int i = 0; i < m; ++i)
      obj += s.weights[static_cast<std::size_t>(i)] * fn[static_cast<std::size_t>(i)];
    if (rows_ok && obj < best_v) {
      best_v = obj;
      best =
          static_cast<long>(run.candidates.size() + static_cast<std::size_t>(&c - results.data()));
    }
  }
  run.solutions.push_back(best);
  run.candidates.insert(run.candidates.end(), results.begin(), results.end());
}

/// The non-dominated feasible candidates (finite, not faults; a failed solver run's feasible
/// points are designs like any other), as indices.
std::vector<std::size_t> front_indices(const std::vector<Candidate>& cs, int m) {
  std::vector<ObjectiveVector> f;
  f.reserve(cs.size());
  const ObjectiveVector nan(static_cast<std::size_t>(m), std::numeric_limits<double>::quiet_NaN());
  for (const auto& c : cs) f.push_back(c.feasible && !c.fault ? c.f : nan);
  return non_dominated(f);
}

/// A gap of the front between two of its points, with the subproblem that fills it.
struct Gap {
  std::size_t a = 0, b = 0;  ///< candidates (two objectives: a's first objective is the smaller)
  double score = 0;          ///< the empty radius around the midpoint, normalized objectives
  ObjectiveVector mid;       ///< the midpoint, raw objectives
};

/// The gaps of `front` (candidate indices), largest first: for two objectives between
/// neighbours along the front; for three between each point and its 6 nearest neighbours, each
/// scored by the distance from the pair's midpoint to the nearest front point (the empty circle
/// there), in objectives normalized by the front's ideal and nadir. Deterministic.
std::vector<Gap> front_gaps(const std::vector<Candidate>& cs, std::vector<std::size_t> front, int m,
                            const ObjectiveVector& lo, const ObjectiveVector& scale) {
  const std::size_t mm = static_cast<std::size_t>(m);
  auto norm = [&](std::size_t c, std::size_t k) { return (cs[c].f[k] - lo[k]) / scale[k]; };
  auto dist2 = [&](std::size_t c, const ObjectiveVector& q) {
    double d = 0;
    for (std::size_t k = 0; k < mm; ++k) d += (norm(c, k) - q[k]) * (norm(c, k) - q[k]);
    return d;
  };
  std::sort(front.begin(), front.end(), [&](std::size_t x, std::size_t y) {
    return cs[x].f < cs[y].f || (cs[x].f == cs[y].f && x < y);
  });
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  if (m == 2) {
    for (std::size_t k = 0; k + 1 < front.size(); ++k) pairs.push_back({front[k], front[k + 1]});
  } else {
    constexpr std::size_t kNeighbours = 6;
    for (std::size_t i = 0; i < front.size(); ++i) {
      ObjectiveVector pi(mm);
      for (std::size_t k = 0; k < mm; ++k) pi[k] = norm(front[i], k);
      std::vector<std::pair<double, std::size_t>> d;
      for (std::size_t j = 0; j < front.size(); ++j)
        if (j != i) d.push_back({dist2(front[j], pi), j});
      const std::size_t kn = std::min(kNeighbours, d.size());
      std::partial_sort(d.begin(), d.begin() + static_cast<long>(kn), d.end());
      for (std::size_t t = 0; t < kn; ++t) {
        const std::size_t a = front[i], b = front[d[t].second];
        pairs.push_back({std::min(a, b), std::max(a, b)});
      }
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  }
  std::vector<Gap> gaps;
  for (const auto& [a, b] : pairs) {
    Gap g;
    g.a = a;
    g.b = b;
    ObjectiveVector q(mm);
    g.mid.resize(mm);
    for (std::size_t k = 0; k < mm; ++k) {
      q[k] = 0.5 * (norm(a, k) + norm(b, k));
      g.mid[k] = 0.5 * (cs[a].f[k] + cs[b].f[k]);
    }
    double r2 = dist2(a, q);
    if (m == 3)
      for (std::size_t c : front) r2 = std::min(r2, dist2(c, q));
    g.score = std::sqrt(r2);
    gaps.push_back(std::move(g));
  }
  std::stable_sort(gaps.begin(), gaps.end(),
                   [](const Gap& x, const Gap& y) { return x.score > y.score; });
  return gaps;
}

/// The hybrid's anchors: quasi-random starts besides the front's best point for the objective (an
/// extreme of the front often lies in a basin of its own, at the bounds, that the exploration's
/// population did not reach).
constexpr int kAnchorQuasiRandomStarts = 11;
/// Each of those starts' evaluations: a short run finds the basin; the polish converges.
constexpr int kScoutEvaluations = 12;
/// The first step of a solve from a point near its answer (each anchor's second solve), a share
/// of each variable's range: the solver's default (a quarter) spends a derivative-free budget on
/// points far from it.
constexpr double kPolishStep = 0.05;

/// The hybrid: NSGA-II explores (population x (generations + 1) evaluations), each objective
/// is then minimized from the front's best point for it (the anchors), and epsilon-constraint
/// subproblems (the first objective minimized, the others at most the gap's midpoint) are placed
/// in the largest gaps of the front found so far, `opts.round` at a time, each started from the
/// midpoint of the gap's ends' designs, until the budget cannot pay for another or no gap is
/// left. A gap whose midpoint is within a quarter of its width of an earlier round's target
/// (that subproblem found nothing inside) is tried once more from the end that meets the bounds
/// best, and after that is a hole of the front, not tried again.
void run_hybrid(MultiObjectiveProblem& p, const ParetoOptions& opts, int threads, ParetoRun& run) {
  const int m = p.objectives();
  const std::size_t mm = static_cast<std::size_t>(m);
  const std::size_t cost_bound =
      p.solve_cost_bound() * static_cast<std::size_t>(opts.starts_per_point);
  if (cost_bound == 0)
    throw std::invalid_argument("the hybrid method needs a bound on a solve's cost");
  const std::size_t budget = static_cast<std::size_t>(opts.evaluations);
  const std::size_t g0 = p.gradient_evaluations(), u0 = p.unrecorded_evaluations();
  auto used = [&] {
    run.gradient_evaluations = p.gradient_evaluations() - g0;
    run.unrecorded_evaluations = p.unrecorded_evaluations() - u0;
    return evaluation_cost(run);
  };
  // 1. Exploration.
  run_nsga2(p, opts, threads, run);
  // 2. Anchors, from the front's best point for each objective.
  std::vector<std::size_t> front = front_indices(run.candidates, m);
  if (front.empty()) {
    run.error = "the exploration found no feasible design";
    used();
    return;
  }
  // The objectives of some candidates (a front: never empty after the exploration's check).
  auto objectives_of = [&](const std::vector<std::size_t>& cs) {
    std::vector<ObjectiveVector> f;
    f.reserve(cs.size());
    for (std::size_t c : cs) f.push_back(run.candidates[c].f);
    return f;
  };
  std::size_t solved = 0, gaps = 0;  // anchor solves and gap subproblems so far (their seeds)
  auto solve_all = [&](const std::vector<Scalarization>& subs,
                       const std::vector<std::vector<double>>& starts, bool anchors,
                       const std::vector<int>& extra = {}) {
    std::vector<SolveTask> tasks;
    for (std::size_t k = 0; k < subs.size(); ++k) {
      // Separate streams for the anchors and the gaps, each indexed by its solve.
      const std::uint64_t seed =
          derive_seed(derive_seed(opts.seed, anchors ? 1 : 2), (anchors ? solved : gaps) + k);
      const int more = k < extra.size() ? extra[k] : 0;
      tasks.push_back({subs[k], starts[k], opts.starts_per_point - 1 + more, seed});
    }
    std::vector<std::vector<Candidate>> results = p.solve_batch(tasks, threads);
    if (!anchors)
      for (std::size_t k = 0; k < subs.size(); ++k)
        for (auto& c : results[k]) c.subproblem = static_cast<int>(run.solutions.size() + k);
    for (std::size_t k = 0; k < subs.size(); ++k) {
      if (anchors)
        run.candidates.insert(run.candidates.end(), results[k].begin(), results[k].end());
      else
        add_subproblem(subs[k], results[k], m, run);
    }
    if (opts.progress && !anchors) {  // the total: those done and those the budget can still pay
      const std::size_t left = budget > used() ? (budget - used()) / cost_bound : 0;
      opts.progress(static_cast<int>(run.solutions.size()),
                    static_cast<int>(run.solutions.size() + left));
    }
  };
  // Each objective minimized from the front's two best points for it, then once more from the
  // best design found for it (a fresh start of the solver near the minimum): the extremes fix
  // much of the hypervolume and the normalization of every gap.
  const ObjectiveVector zeros(mm, 0.0), ones(mm, 1.0);
  auto best_for = [&](int i, const std::vector<std::size_t>& among, std::size_t skip) {
    std::size_t best = std::numeric_limits<std::size_t>::max();
    for (std::size_t c : among) {
      if (c == skip || !run.candidates[c].feasible || run.candidates[c].fault) continue;
      if (best == std::numeric_limits<std::size_t>::max() ||
          run.candidates[c].f[static_cast<std::size_t>(i)] <
              run.candidates[best].f[static_cast<std::size_t>(i)])
        best = c;
    }
    return best;
  };
  // Per objective: the best point with its quasi-random starts, the second best, the polish.
  const std::size_t anchor_cost =
      mm * (3 * cost_bound + kAnchorQuasiRandomStarts * p.solve_cost_bound(kScoutEvaluations));
  if (used() + anchor_cost <= budget) {
    std::vector<Scalarization> subs;
    std::vector<std::vector<double>> starts;
    std::vector<int> extra;
    for (int i = 0; i < m; ++i) {
      const std::size_t b1 = best_for(i, front, std::numeric_limits<std::size_t>::max());
      const std::size_t b2 = best_for(i, front, b1);
      for (std::size_t b : {b1, b2}) {
        if (b == std::numeric_limits<std::size_t>::max()) continue;
        subs.push_back({unit(m, i),
                        {},
                        zeros,
                        ones,
                        "anchor " + std::to_string(i) + " start " + std::to_string(starts.size())});
        starts.push_back(run.candidates[b].x);
        extra.push_back(b == b1 ? kAnchorQuasiRandomStarts : 0);
        if (b == b1) subs.back().max_evals = kScoutEvaluations;  // scouting for basins
      }
    }
    solve_all(subs, starts, true, extra);
    solved += subs.size();
    subs.clear();
    starts.clear();
    std::vector<std::size_t> all(run.candidates.size());
    for (std::size_t c = 0; c < all.size(); ++c) all[c] = c;
    for (int i = 0; i < m; ++i) {
      const std::size_t b = best_for(i, all, std::numeric_limits<std::size_t>::max());
      subs.push_back(
          {unit(m, i), {}, zeros, ones, "anchor " + std::to_string(i) + " again", kPolishStep});
      starts.push_back(run.candidates[b].x);
    }
    solve_all(subs, starts, true);
    solved += subs.size();
    for (std::size_t c = all.size(); c < run.candidates.size(); ++c) all.push_back(c);
    for (int i = 0; i < m; ++i)  // each objective's best design found
      run.anchors.push_back(
          run.candidates[best_for(i, all, std::numeric_limits<std::size_t>::max())].x);
  }
  // 3. Gap rounds.
  // Earlier rounds' targets (midpoints, raw objectives), whether a second subproblem was placed
  // there, and whether the gap has been counted as a hole.
  struct Tried {
    ObjectiveVector mid;
    bool both = false, counted = false;
  };
  std::vector<Tried> targets;
  while (true) {
    const std::size_t spent = used();
    if (spent + cost_bound > budget) break;
    const std::size_t fit =
        std::min<std::size_t>(static_cast<std::size_t>(opts.round), (budget - spent) / cost_bound);
    front = front_indices(run.candidates, m);
    ObjectiveVector lo, hi, scale(mm);
    ideal_nadir(objectives_of(front), lo, hi);
    for (std::size_t k = 0; k < mm; ++k) scale[k] = hi[k] > lo[k] ? hi[k] - lo[k] : 1.0;
    run.utopia = lo;
    run.nadir = hi;
    std::vector<Scalarization> subs;
    std::vector<std::vector<double>> starts;
    const std::size_t earlier = targets.size();  // targets of earlier rounds
    for (const Gap& g : front_gaps(run.candidates, front, m, lo, scale)) {
      if (subs.size() == fit) break;
      if (g.score < 1e-6) break;  // the front is filled to the solver's precision
      // A target within a quarter of the gap's width of this gap's midpoint.
      auto near = [&](const Tried& t) {
        double d2 = 0;
        for (std::size_t k = 0; k < mm; ++k) {
          const double d = (g.mid[k] - t.mid[k]) / scale[k];
          d2 += d * d;
        }
        return std::sqrt(d2) < 0.5 * g.score;
      };
      bool this_round = false;  // (three objectives: neighbouring pairs share midpoints)
      for (std::size_t t = earlier; t < targets.size() && !this_round; ++t)
        this_round = near(targets[t]);
      if (this_round) continue;
      Tried* tried = nullptr;
      for (std::size_t t = 0; t < earlier && !tried; ++t)
        if (near(targets[t])) tried = &targets[t];
      if (tried && tried->both) {
        if (!tried->counted) ++run.holes_skipped;
        tried->counted = true;
        continue;
      }
      // Minimized: the objective along which the gap's ends differ least (normalized); the
      // others at most the midpoint -- so the bounds cut the gap across its longest extent.
      std::size_t kmin = 0;
      double dmin = kInf;
      for (std::size_t k = 0; k < mm; ++k) {
        const double d = std::abs(run.candidates[g.a].f[k] - run.candidates[g.b].f[k]) / scale[k];
        if (d < dmin) {
          dmin = d;
          kmin = k;
        }
      }
      Scalarization s;
      s.label = "gap " + std::to_string(run.solutions.size() + subs.size());
      s.shift = lo;
      s.scale = scale;
      s.weights = unit(m, static_cast<int>(kmin));
      for (std::size_t k = 0; k < mm; ++k)
        if (k != kmin)
          s.rows.push_back({unit(m, static_cast<int>(k)), (g.mid[k] - lo[k]) / scale[k]});
      // The end that meets the bounds best.
      auto excess = [&](std::size_t c) {
        double e = -kInf;
        for (std::size_t k = 0; k < mm; ++k)
          if (k != kmin) e = std::max(e, (run.candidates[c].f[k] - g.mid[k]) / scale[k]);
        return e;
      };
      if (tried) {  // found nothing inside from the designs' midpoint: once more from an end
        starts.push_back(run.candidates[excess(g.b) < excess(g.a) ? g.b : g.a].x);
        tried->both = true;
        tried->mid = g.mid;
      } else {  // first from the designs' midpoint: neighbours along a curved ridge of the
                // design space have their front between them there
        std::vector<double> xm = run.candidates[g.a].x;
        for (std::size_t j = 0; j < xm.size(); ++j)
          xm[j] = 0.5 * (xm[j] + run.candidates[g.b].x[j]);
        starts.push_back(xm);
        targets.push_back({g.mid, false, false});
      }
      subs.push_back(std::move(s));
    }
    if (subs.empty()) break;
    solve_all(subs, starts, false);
    gaps += subs.size();
  }
  // The final front's ideal and nadir (also when the budget ended before any gap round).
  front = front_indices(run.candidates, m);
  ideal_nadir(objectives_of(front), run.utopia, run.nadir);
  run.subproblems = static_cast<int>(run.solutions.size());
  used();
}

}  // namespace

std::vector<std::vector<Candidate>> MultiObjectiveProblem::solve_batch(
    const std::vector<SolveTask>& tasks, int threads, const std::function<void()>& solved) {
  std::vector<std::vector<Candidate>> out(tasks.size());
  auto one = [&](std::size_t k) {
    const SolveTask& t = tasks[k];
    out[k] = solve(t.s, t.start, t.extra_starts, t.seed);
    if (solved) solved();
  };
  par::in_arena(threads, [&] {
    if (concurrent())
      par::for_each(tasks.size(), one);
    else
      for (std::size_t k = 0; k < tasks.size(); ++k) one(k);
  });
  return out;
}

std::vector<std::vector<double>> split_points(const std::vector<double>& flat, std::size_t dim) {
  std::vector<std::vector<double>> xs(dim > 0 ? flat.size() / dim : 0);
  for (std::size_t i = 0; i < xs.size(); ++i)
    xs[i].assign(flat.begin() + static_cast<std::ptrdiff_t>(i * dim),
                 flat.begin() + static_cast<std::ptrdiff_t>((i + 1) * dim));
  return xs;
}

std::vector<ObjectiveVector> simplex_lattice(int m, int points) {
  std::vector<ObjectiveVector> out;
  if (m == 2) {
    for (int k = 0; k < points; ++k) {
      const double a = points == 1 ? 0.5 : static_cast<double>(k) / (points - 1);
      out.push_back({a, 1 - a});
    }
    return out;
  }
  if (m != 3) throw std::invalid_argument("two or three objectives");
  int q = 1;
  while ((q + 1) * (q + 2) / 2 < points) ++q;
  for (int i = 0; i <= q; ++i)
    for (int j = 0; i + j <= q; ++j)
      out.push_back({double(i) / q, double(j) / q, double(q - i - j) / q});
  return out;
}

std::vector<FieldIssue> ParetoOptions::validate() const {
  std::vector<FieldIssue> e;
  auto integer = [&](const char* field, long long v, long long lo, long long hi) {
    check_integer(e, field, v, lo, hi);
  };
  const bool nsga = method == "nsga2" || method == "hybrid";
  if (!nsga && method != "nnc" && method != "epsilon_constraint" && method != "weighted_sum")
    e.push_back({"method", "unknown Pareto method \"" + method +
                               "\": expected nnc, epsilon_constraint, weighted_sum, nsga2 or "
                               "hybrid"});
  integer("points", points, nsga ? kMinPopulation : 2, kMaxPoints);
  integer("evaluations", evaluations, kMinBudget, kMaxBudget);
  integer("round", round, 1, 1000);
  const long long explore = nsga2_population(points) * (static_cast<long long>(generations) + 1);
  if (method == "hybrid" && explore > static_cast<long long>(evaluations))
    e.push_back({"generations", "the hybrid's exploration (population x (generations + 1) = " +
                                    std::to_string(explore) +
                                    " evaluations) exceeds its budget of " +
                                    std::to_string(evaluations) + " evaluations"});
  integer("starts_per_point", starts_per_point, 1, kMaxStarts);
  if (anchor_starts) integer("anchor_starts", *anchor_starts, 1, kMaxStarts);
  integer("generations", generations, 1, kMaxGenerations);
  check_integer(e, "threads", threads, 0);
  return e;
}

ParetoRun run_pareto(MultiObjectiveProblem& p, const ParetoOptions& opts) {
  const auto t0 = std::chrono::steady_clock::now();
  throw_if_invalid(opts.validate(), "Pareto options");
  const int m = p.objectives();
  if (m < 2 || m > 3) throw std::invalid_argument("a Pareto study has two or three objectives");
  ParetoRun run;
  run.method = opts.method;
  const int threads = opts.threads <= 0 ? par::default_concurrency() : opts.threads;
  const std::size_t g0 = p.gradient_evaluations(), u0 = p.unrecorded_evaluations();
  if (opts.method == "nsga2") {
    run_nsga2(p, opts, threads, run);
    run.seconds = seconds_since(t0);
    return run;
  }
  if (opts.method == "hybrid") {
    run_hybrid(p, opts, threads, run);
    run.seconds = seconds_since(t0);
    return run;
  }
  const int anchor_starts = opts.anchor_starts.value_or(opts.starts_per_point + 3);
  run.anchor_starts = anchor_starts;
  // 1. Anchors, lexicographic: each objective minimized alone (raw objectives), then the sum of
  // the others with it held at its minimum -- a plain minimum can be weakly dominated (ZDT's f1 = 0
  // holds for any g), which would misplace the utopia point and the NNC hyperplane.
  const Anchors an = solve_anchors(p, opts, m, anchor_starts, threads, run);
  if (!run.error.empty()) {  // no normalization: the subproblems cannot be set up
    run.anchors.clear();
    run.gradient_evaluations = p.gradient_evaluations() - g0;
    run.unrecorded_evaluations = p.unrecorded_evaluations() - u0;
    run.seconds = seconds_since(t0);
    return run;
  }
  const Normalization nz = normalize(an.f, m, run);
  // 2. The subproblems.
  std::vector<Scalarization> subs;
  std::vector<std::vector<double>> warm;
  for (const ObjectiveVector& a : simplex_lattice(m, opts.points)) {
    subs.push_back(make_subproblem(opts.method, a, m, subs.size(), run, nz));
    warm.push_back(warm_start(opts.method, a, m, run.anchors));
  }
  const std::vector<std::vector<Candidate>> results =
      solve_subproblems(p, opts, subs, warm, threads);
  for (std::size_t k = 0; k < results.size(); ++k) add_subproblem(subs[k], results[k], m, run);
  run.subproblems = static_cast<int>(subs.size());
  run.gradient_evaluations = p.gradient_evaluations() - g0;
  run.unrecorded_evaluations = p.unrecorded_evaluations() - u0;
  run.seconds = seconds_since(t0);
  return run;
}

}  // namespace spm::optim
