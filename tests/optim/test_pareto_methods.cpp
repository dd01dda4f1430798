// The multi-objective methods on known fronts: ZDT1 (convex) and ZDT2 (non-convex).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "spm/optim/nlp.hpp"
#include "spm/optim/pareto_methods.hpp"

namespace spm::optim {
namespace {

/// ZDT1/ZDT2/ZDT3 with 3 variables in [0, 1]: f1 = x1, g = 1 + 4.5 (x2 + x3),
/// f2 = g (1 - sqrt(f1/g)) (ZDT1), g (1 - (f1/g)^2) (ZDT2) or g (1 - sqrt(f1/g) - (f1/g)
/// sin(10 pi f1)) (ZDT3, a front in five pieces). Front: g = 1 (for ZDT3 its non-dominated part).
class Zdt : public MultiObjectiveProblem {
 public:
  explicit Zdt(bool convex, int max_evals = 800, bool disconnected = false)
      : convex_(convex), disconnected_(disconnected), max_evals_(max_evals) {}
  int objectives() const override { return 2; }
  std::vector<double> lower() const override { return {0, 0, 0}; }
  std::vector<double> upper() const override { return {1, 1, 1}; }
  std::vector<double> start() const override { return {0.5, 0.5, 0.5}; }
  bool concurrent() const override { return true; }
  std::size_t solve_cost_bound(int max_evals) const override {
    return static_cast<std::size_t>(max_evals > 0 ? std::min(max_evals, max_evals_) : max_evals_);
  }
  ObjectiveVector f(const double* x) const {
    const double g = 1 + 4.5 * (x[1] + x[2]), r = x[0] / g;
    if (disconnected_)
      return {x[0], g * (1 - std::sqrt(r) - r * std::sin(10 * std::numbers::pi * x[0]))};
    return {x[0], g * (1 - (convex_ ? std::sqrt(r) : r * r))};
  }
  Candidate evaluate(const std::vector<double>& x) override {
    return {x, f(x.data()), true, -1, 0};
  }

  std::vector<Candidate> solve(const Scalarization& s, const std::vector<double>& start, int extra,
                               std::uint64_t seed) override {
    struct Nlp : NlpProblem {
      const Zdt* z;
      const Scalarization* s;
      std::vector<Candidate>* log;
      int n() const override { return 3; }
      int m() const override { return static_cast<int>(s->rows.size()); }
      void bounds(double* lo, double* hi) const override {
        for (int j = 0; j < 3; ++j) {
          lo[j] = 0;
          hi[j] = 1;
        }
      }
      void constraint_bounds(double* lo, double* hi) const override {
        for (std::size_t r = 0; r < s->rows.size(); ++r) {
          lo[r] = -std::numeric_limits<double>::infinity();
          hi[r] = s->rows[r].second;
        }
      }
      bool eval(const double* x, double& f, double* g) override {
        const ObjectiveVector fv = z->f(x);
        log->push_back({std::vector<double>(x, x + 3), fv, true, -1, 0});
        ObjectiveVector fn(2);
        for (int i = 0; i < 2; ++i) fn[i] = (fv[i] - s->shift[i]) / s->scale[i];
        f = s->weights[0] * fn[0] + s->weights[1] * fn[1];
        for (std::size_t r = 0; r < s->rows.size(); ++r)
          g[r] = s->rows[r].first[0] * fn[0] + s->rows[r].first[1] * fn[1];
        return true;
      }
      bool gradient(const double*, double*, double*) override { return false; }
    };
    std::vector<Candidate> log;
    Nlp nlp;
    nlp.z = this;
    nlp.s = &s;
    nlp.log = &log;
    SolverOptions o;
    o.algorithm = "nlopt:LN_COBYLA";
    o.max_evals = max_evals_;
    o.nlopt.xtol_rel = 1e-9;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    solve_one(nlp, start, o);
    for (int k = 0; k < extra; ++k) solve_one(nlp, {u(rng), u(rng), u(rng)}, o);
    return log;
  }

 private:
  static void solve_one(NlpProblem& nlp, std::vector<double> x0, const SolverOptions& o) {
    for (double& v : x0) v = std::min(1.0, std::max(0.0, v));
    try {
      ::spm::optim::solve(nlp, x0, o);
    } catch (const NonFiniteError&) {
      // COBYLA can break down on these linear subproblems and propose a NaN point; it is
      // stopped before that point is evaluated, and what it evaluated is in the log.
    }
  }
  bool convex_, disconnected_;
  int max_evals_;
};

/// The non-dominated points of a run and their largest distance to the true front.
struct FrontCheck {
  std::vector<ObjectiveVector> front;
  double worst_distance = 0, largest_gap = 0;
};
FrontCheck check(const ParetoRun& run, bool convex) {
  std::vector<ObjectiveVector> f;
  for (const auto& c : run.candidates) f.push_back(c.f);
  FrontCheck out;
  for (std::size_t i : non_dominated(f)) out.front.push_back(f[i]);
  // Each subproblem's solution lies on the true front.
  std::vector<double> f1;
  for (long s : run.solutions) {
    if (s < 0) {
      out.worst_distance = 1e9;
      continue;
    }
    const auto& p = run.candidates[static_cast<std::size_t>(s)].f;
    const double truth = convex ? 1 - std::sqrt(p[0]) : 1 - p[0] * p[0];
    out.worst_distance = std::max(out.worst_distance, std::abs(p[1] - truth));
    f1.push_back(p[0]);
  }
  std::sort(f1.begin(), f1.end());
  for (std::size_t k = 1; k < f1.size(); ++k)
    out.largest_gap = std::max(out.largest_gap, f1[k] - f1[k - 1]);
  return out;
}

/// The best point of each subproblem (what a scalarization method contributes on its own).
std::vector<ObjectiveVector> subproblem_optima(const ParetoRun& run, const ParetoOptions&) {
  std::vector<ObjectiveVector> best;
  for (long s : run.solutions)
    if (s >= 0) best.push_back(run.candidates[static_cast<std::size_t>(s)].f);
  return best;
}

double true_hypervolume(bool convex, const ObjectiveVector& ref) {
  std::vector<ObjectiveVector> pts;
  for (int k = 0; k <= 20000; ++k) {
    const double a = k / 20000.0;
    pts.push_back({a, convex ? 1 - std::sqrt(a) : 1 - a * a});
  }
  return hypervolume(pts, ref);
}

TEST(ParetoMethods, NncAndEpsilonConstraintReachConvexAndNonConvexFronts) {
  for (bool convex : {true, false})
    for (const char* method : {"nnc", "epsilon_constraint"}) {
      Zdt z(convex);
      ParetoOptions o;
      o.method = method;
      o.points = 11;
      o.starts_per_point = 2;
      const ParetoRun run = run_pareto(z, o);
      const FrontCheck c = check(run, convex);

      // COBYLA stops at xtol_rel 1e-9: every subproblem's solution lies on the front to 1e-4,
      // and they spread over it. NNC spaces them along the front (gap in f1 < 0.25 with 11
      // points); the epsilon-constraint evenly in f2, so on ZDT2 its step in f1 near f2 = 1 is
      // sqrt(0.1) = 0.316.
      EXPECT_LT(c.worst_distance, 1e-4) << method << (convex ? " ZDT1" : " ZDT2");
      EXPECT_LT(c.largest_gap, std::string(method) == "nnc" ? 0.25 : 0.33)
          << method << (convex ? " ZDT1" : " ZDT2");
      // Evenly spread: every subproblem's optimum is on the front, f1 from 0 to 1.
      EXPECT_NEAR(run.utopia[0], 0.0, 1e-6);
      EXPECT_NEAR(run.nadir[0], 1.0, 1e-6);
      const ObjectiveVector ref{1.1, 1.1};
      std::vector<ObjectiveVector> front = c.front;
      EXPECT_GT(hypervolume(front, ref) / true_hypervolume(convex, ref), 0.95) << method;
    }
}

TEST(ParetoMethods, WeightedSumMissesTheNonConvexPart) {
  ParetoOptions o;
  o.method = "weighted_sum";
  o.points = 11;
  // Convex: the subproblem optima spread over the front.
  Zdt convex(true);
  const ParetoRun a = run_pareto(convex, o);
  int interior = 0;
  for (const auto& p : subproblem_optima(a, o)) interior += p[0] > 0.1 && p[0] < 0.9 ? 1 : 0;
  EXPECT_GE(interior, 2);  // weights 0.4 .. 0.6 land inside (the slope of 1 - sqrt(f1))
  // Non-convex: every subproblem ends at one of the two extremes (the expected failure).
  Zdt nonconvex(false);
  const ParetoRun b = run_pareto(nonconvex, o);
  for (const auto& p : subproblem_optima(b, o)) EXPECT_TRUE(p[0] < 0.02 || p[0] > 0.98) << p[0];
}

TEST(ParetoMethods, OptionsValidateNamesEachFieldAndRunParetoEnforcesIt) {
  ParetoOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.method = "nsga2";
  o.points = ParetoOptions::kMinPopulation - 1;  // a population too small for NSGA-II ...
  EXPECT_EQ(o.validate().size(), 1u);
  o.method = "nnc";  // ... is enough subproblems for nnc
  EXPECT_TRUE(o.validate().empty());
  o.method = "simplex";
  o.points = 1;
  o.starts_per_point = 0;
  o.anchor_starts = ParetoOptions::kMaxStarts + 1;
  o.generations = 0;
  o.threads = -1;
  std::vector<std::string> fields;
  for (const FieldIssue& i : o.validate()) fields.push_back(i.field);
  EXPECT_EQ(fields, (std::vector<std::string>{"method", "points", "starts_per_point",
                                              "anchor_starts", "generations", "threads"}));
  Zdt z(true);
  EXPECT_THROW(run_pareto(z, o), std::invalid_argument);
}

TEST(ParetoMethods, Nsga2ApproachesTheTrueHypervolume) {
  Zdt z(true);
  ParetoOptions o;
  o.method = "nsga2";
  o.points = 40;
  o.generations = 150;
  o.seed = 3;
  const ParetoRun run = run_pareto(z, o);
  EXPECT_EQ(run.candidates.size(), 40u * 151u);
  const ObjectiveVector ref{1.1, 1.1};
  std::vector<ObjectiveVector> f;
  for (const auto& c : run.candidates) f.push_back(c.f);
  std::vector<ObjectiveVector> front;
  for (std::size_t i : non_dominated(f)) front.push_back(f[i]);
  // A population of 40 over 150 generations: within 3% of the true hypervolume.
  EXPECT_GT(hypervolume(front, ref) / true_hypervolume(true, ref), 0.97);
  // Deterministic for a seed.
  const ParetoRun again = run_pareto(z, o);
  ASSERT_EQ(again.candidates.size(), run.candidates.size());
  EXPECT_EQ(again.candidates.back().x, run.candidates.back().x);
}

/// The true front's hypervolume: g = 1 sampled densely, its non-dominated part.
double true_hypervolume(const Zdt& z, const ObjectiveVector& ref) {
  std::vector<ObjectiveVector> pts;
  for (int k = 0; k <= 20000; ++k) {
    const double x[3] = {k / 20000.0, 0, 0};
    pts.push_back(z.f(x));
  }
  std::vector<ObjectiveVector> front;
  for (std::size_t i : non_dominated(pts)) front.push_back(pts[i]);
  return hypervolume(front, ref);
}

double run_share(const ParetoRun& run, const Zdt& z, const ObjectiveVector& ref) {
  std::vector<ObjectiveVector> f;
  for (const auto& c : run.candidates) f.push_back(c.f);
  std::vector<ObjectiveVector> front;
  for (std::size_t i : non_dominated(f)) front.push_back(f[i]);
  return hypervolume(front, ref) / true_hypervolume(z, ref);
}

TEST(ParetoMethods, HybridFillsConvexNonConvexAndDisconnectedFrontsWithinItsBudget) {
  const ObjectiveVector ref{1.1, 1.1};
  struct Case {
    const char* name;
    bool convex, disconnected;
  };
  for (const Case& k :
       {Case{"ZDT1", true, false}, Case{"ZDT2", false, false}, Case{"ZDT3", true, true}}) {
    Zdt z(k.convex, 30, k.disconnected);
    ParetoOptions o;
    o.method = "hybrid";
    o.points = 40;
    o.generations = 14;  // 600 evaluations of exploration, as the default
    o.evaluations = 2000;
    o.seed = 5;
    o.threads = 2;
    const ParetoRun run = run_pareto(z, o);
    // The budget holds: every evaluation counted (this problem has no gradients), and no round
    // was started that could not be paid for in full.
    EXPECT_LE(evaluation_cost(run), 2000u) << k.name;
    EXPECT_GT(evaluation_cost(run), 2000u - 30u * 8u) << k.name;
    EXPECT_EQ(run.gradient_evaluations, 0u);
    // Measured with this seed: 0.994, 0.985, 0.984 of the true hypervolume (NSGA-II alone on the
    // same budget: 0.994, 0.993, 0.973; these 3-variable fronts are easy for it, the fronts
    // suite is where the methods differ). Within 3%: the measured values less a margin for
    // another machine's rounding.
    EXPECT_GT(run_share(run, z, ref), 0.97) << k.name;
    // ZDT3's front is in pieces: on a larger budget the gaps between them, each tried twice (from
    // the ends' designs' midpoint, then from an end), are found to be holes and not tried again,
    // and the budget goes to the pieces
    // (measured: 4 holes, 0.9990 of the true hypervolume with 4000 evaluations).
    if (k.disconnected) {
      ParetoOptions more = o;
      more.evaluations = 4000;
      const ParetoRun big = run_pareto(z, more);
      EXPECT_GT(big.holes_skipped, 0);
      EXPECT_GT(run_share(big, z, ref), run_share(run, z, ref));
    }
    // The same run with one thread: the same evaluations (the rounds do not depend on threads).
    o.threads = 1;
    const ParetoRun one = run_pareto(z, o);
    ASSERT_EQ(one.candidates.size(), run.candidates.size()) << k.name;
    for (std::size_t i = 0; i < run.candidates.size(); ++i)
      ASSERT_EQ(one.candidates[i].x, run.candidates[i].x) << k.name << " candidate " << i;
  }
}

TEST(ParetoMethods, SimplexLattice) {
  EXPECT_EQ(simplex_lattice(2, 3), (std::vector<ObjectiveVector>{{0, 1}, {0.5, 0.5}, {1, 0}}));
  const auto l = simplex_lattice(3, 10);  // q = 3: 10 points
  EXPECT_EQ(l.size(), 10u);
  for (const auto& a : l) EXPECT_NEAR(a[0] + a[1] + a[2], 1.0, 1e-15);
}

}  // namespace
}  // namespace spm::optim
