// Optimize studies on the real model: improvement from the paper's design, agreement between
// NLopt and Ipopt on a smooth problem, determinism across thread counts, infeasible regions.
#include <gtest/gtest.h>

#include "paper_problem.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/paper.hpp"

namespace spm::optim {
namespace {

ProblemSpec smooth_spec() {
  ProblemSpec s = test::paper_problem();
  s.objective = "rms_torque_Nm";
  s.constraints = {{"mean_inverse_cond", 0.5, std::nullopt}, {"serial_margin", 0.2, std::nullopt}};
  return s;
}

OptimizeResult run(const ProblemSpec& s, const std::string& algo, int max_evals, int starts,
                   int threads, std::uint64_t seed = 1) {
  SolverOptions o;
  o.algorithm = algo;
  o.max_evals = max_evals;
  o.nlopt.xtol_rel = 1e-8;
  MultiStartOptions ms;
  ms.starts = starts;
  ms.threads = threads;
  ms.seed = seed;
  return optimize(s, o, ms);
}

TEST(Optimize, ImprovesOnThePaperDesignAndMeetsEveryConstraint) {
  ProblemSpec s = smooth_spec();
  s.constraints = {{"max_cond", std::nullopt, 8.0}, {"serial_margin", 0.1, std::nullopt}};
  const OptimizeResult r = run(s, "nlopt:LN_COBYLA", 600, 4, 0);
  ASSERT_TRUE(r.reference.feasible);
  ASSERT_TRUE(r.found);
  EXPECT_LT(r.best.objective, r.reference.objective);
  EXPECT_LT(r.best.objective, 0.5 * r.reference.objective);  // gravity torque largely removed
  EXPECT_LE(r.best.metrics.max_cond, 8.0 * (1 + 1e-6));
  EXPECT_GE(r.best.metrics.serial_margin, 0.1 * (1 - 1e-6));
  // The best point re-evaluates to the same numbers.
  const PointEval again = evaluate_point(s, r.best.x);
  EXPECT_EQ(again.objective, r.best.objective);
  EXPECT_TRUE(again.feasible);
}

TEST(Optimize, NloptAndIpoptAgreeOnASmoothProblem) {
  const ProblemSpec s = smooth_spec();
  const OptimizeResult a = run(s, "ipopt", 300, 3, 0);
  const OptimizeResult b = run(s, "nlopt:LD_SLSQP", 300, 3, 0);
  const OptimizeResult c = run(s, "nlopt:LN_COBYLA", 2000, 3, 0);
  ASSERT_TRUE(a.found && b.found && c.found);
  // Each solver stops on its own tolerances (Ipopt tol 1e-8, NLopt xtol_rel 1e-8) and the
  // constraints are met to 1e-6: the optima agree to 1e-5 relative.
  EXPECT_NEAR(a.best.objective, b.best.objective, 1e-5 * a.best.objective);
  EXPECT_NEAR(a.best.objective, c.best.objective, 1e-5 * a.best.objective);
  for (std::size_t j = 0; j < a.best.x.size(); ++j)
    EXPECT_NEAR(a.best.x[j], b.best.x[j], 1e-2) << j;
  EXPECT_EQ(a.formulation, Formulation::Epigraph);
  EXPECT_EQ(c.formulation, Formulation::Direct);
}

void expect_same(const OptimizeResult& a, const OptimizeResult& b) {
  ASSERT_EQ(a.starts.size(), b.starts.size());
  EXPECT_EQ(a.best.x, b.best.x);
  EXPECT_EQ(a.best_start, b.best_start);
  for (std::size_t s = 0; s < a.starts.size(); ++s) {
    EXPECT_EQ(a.starts[s].x_end, b.starts[s].x_end) << s;
    EXPECT_EQ(a.starts[s].solve.status, b.starts[s].solve.status) << s;
    ASSERT_EQ(a.starts[s].history.size(), b.starts[s].history.size()) << s;
    for (std::size_t k = 0; k < a.starts[s].history.size(); ++k)
      EXPECT_EQ(a.starts[s].history[k].x, b.starts[s].history[k].x) << s << " " << k;
  }
}

TEST(Optimize, ResultsDoNotDependOnTheThreadCount) {
  const ProblemSpec s = smooth_spec();
  // Deterministic local search, a stochastic global one (NLopt's per-thread seed) and a
  // gradient-based one (parallel AD inside each solve).
  for (const auto& [algo, evals] : {std::pair<const char*, int>{"nlopt:LN_COBYLA", 200},
                                    {"nlopt:GN_ISRES", 300},
                                    {"nlopt:LD_SLSQP", 60},
                                    {"ipopt", 60}}) {
    const OptimizeResult one = run(s, algo, evals, 4, 1, 7);
    const OptimizeResult all = run(s, algo, evals, 4, 2, 7);
    EXPECT_EQ(one.threads, 1);
    EXPECT_EQ(all.threads, 2);
    expect_same(one, all);
    // And again with the same thread count: the seeds, not the schedule, decide.
    expect_same(all, run(s, algo, evals, 4, 2, 7));
  }
}

TEST(Optimize, InfeasibleRegionsAreRecordedAndAFeasibleBestReturned) {
  ProblemSpec s = smooth_spec();
  // Short arcs cannot reach: much of this box has no IK root on the path.
  s.variables = {{"alpha1_deg", 20, 100}, {"alpha2_deg", 20, 100}};
  s.constraints = {{"serial_margin", 0.1, std::nullopt}};
  for (const char* algo : {"nlopt:LN_COBYLA", "ipopt", "nlopt:GN_CRS2_LM"}) {
    const OptimizeResult r = run(s, algo, 300, 6, 0);
    std::size_t infeasible = 0, total = 0;
    for (const auto& st : r.starts)
      for (const auto& p : st.history) {
        ++total;
        if (!p.design_feasible) {
          ++infeasible;
          EXPECT_NE(p.infeasibility.reason, Reason::None);
          EXPECT_TRUE(std::isnan(p.objective));
        }
      }
    EXPECT_GT(infeasible, 0u) << algo;
    ASSERT_TRUE(r.found) << algo;
    EXPECT_TRUE(r.best.feasible);
    EXPECT_TRUE(evaluate_point(s, r.best.x).design_feasible);
    EXPECT_LE(r.evaluations, total);
  }
}

}  // namespace
}  // namespace spm::optim
