// Faults are isolated: an evaluation that throws or gives a non-finite metric is recorded with
// its reason and the study goes on; a start whose solver fails is marked failed and never gives
// the best design; designs at the edges of the ranges, near singularities, and trajectories with
// a zero nutation angle give results or reasons, never NaN in a result or an exception.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <map>
#include <mutex>

#include "memory_journal.hpp"
#include "spm/optim/design_pareto.hpp"
#include "spm/optim/design_space.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/optim/pareto_methods.hpp"
#include "spm/paper.hpp"

namespace spm::optim {
namespace {

ProblemSpec spec_for(const Trajectory& traj = HarmonicTrajectory::paper()) {
  ProblemSpec s;
  s.base = paper_design();
  s.samples = std::make_shared<const std::vector<PoseSample>>(sample(traj, TimeGrid{0, 6.5, 0.05}));
  s.variables = {{"alpha1_deg", 45, 120}, {"alpha2_deg", 45, 120}, {"beta_deg", 15, 80}};
  s.objective = "rms_torque_Nm";
  s.constraints = {{"serial_margin", 0.1, std::nullopt}};
  return s;
}

using test::MemoryJournal;

OptimizeResult run(const ProblemSpec& s, const std::string& algo, int max_evals, int starts,
                   const RunContext& ctx = {}) {
  SolverOptions o;
  o.algorithm = algo;
  o.max_evals = max_evals;
  MultiStartOptions ms;
  ms.starts = starts;
  ms.threads = 2;
  return optimize(s, o, ms, ctx);
}

TEST(Faults, AnEvaluationThatThrowsIsRecordedWithItsReasonAndTheStudyGoesOn) {
  ProblemSpec s = spec_for();
  for (const char* algo : {"nlopt:LN_COBYLA", "ipopt", "nlopt:LD_SLSQP"}) {
    SCOPED_TRACE(algo);
    auto journal = std::make_shared<MemoryJournal>();
    RunContext ctx = RunContext::recording_to(*journal);
    ctx.before_evaluation = [](const std::vector<double>& x) {
      if (x[0] > 100) throw std::runtime_error("injected failure");
    };
    const OptimizeResult r = run(s, algo, 200, 4, ctx);
    std::size_t faults = 0;
    for (const auto& st : r.starts) {
      EXPECT_FALSE(st.interrupted);
      // Nothing escaped into the solver: a start fails only by never reaching a feasible
      // design (the injected region can trap COBYLA), never by the injected exception.
      if (st.failed) {
        EXPECT_EQ(st.error.find("no feasible design in its"), 0u) << st.error;
        for (const auto& p : st.history) EXPECT_FALSE(p.feasible);
      } else {
        EXPECT_TRUE(st.error.empty()) << st.error;
      }
      for (const auto& p : st.history) {
        if (p.x[0] > 100) {
          ++faults;
          EXPECT_EQ(p.fault, "exception: injected failure");
          EXPECT_EQ(failure_reason(p), "exception");
          EXPECT_FALSE(p.design_feasible);
          EXPECT_FALSE(p.feasible);
          EXPECT_TRUE(std::isnan(p.objective));
        } else {
          EXPECT_TRUE(p.fault.empty()) << p.fault;
        }
      }
      // Every evaluation of a finished start is in the journal, in order, with its fault.
      const auto& rec = journal->rows[st.task];
      ASSERT_EQ(rec.size(), st.history.size());
      for (std::size_t k = 0; k < rec.size(); ++k) EXPECT_EQ(rec.at(k).fault, st.history[k].fault);
      EXPECT_TRUE(journal->done.count(st.task));
    }
    EXPECT_GT(faults, 0u) << "the bounds reach x0 > 100: some start must have asked there";
    ASSERT_TRUE(r.found);
    EXPECT_LE(r.best.x[0], 100.0);
    EXPECT_TRUE(r.best.fault.empty());
  }
}

TEST(Faults, ANonFiniteMetricIsAFaultNotAResult) {
  // Zero nutation (phi = 0 throughout): the Euler-angle split is undefined at every sample, so
  // the split's metrics do not exist; the total torque does.
  std::array<HarmonicAngle, 3> angles = HarmonicTrajectory::paper().angles();
  angles[1] = HarmonicAngle{};  // phi, the nutation: 0
  ProblemSpec s = spec_for(HarmonicTrajectory(angles));
  s.constraints.clear();
  const PointEval base = evaluate_point(s, s.start());
  ASSERT_TRUE(base.design_feasible) << base.infeasibility.message();
  EXPECT_EQ(base.metrics.split_samples, 0u);
  EXPECT_TRUE(std::isfinite(base.metrics.rms_torque_Nm));
  EXPECT_TRUE(base.feasible);
  s.objective = "rms_tau_grav_Nm";
  const PointEval p = evaluate_point(s, s.start());
  EXPECT_TRUE(p.design_feasible);
  EXPECT_FALSE(p.feasible);
  EXPECT_EQ(failure_reason(p), "non_finite_metric");
  EXPECT_NE(p.fault.find("rms_tau_grav_Nm"), std::string::npos) << p.fault;
  // An optimization of it stops at the first such evaluation, which never reaches the solver:
  // every start failed, nothing found, nothing thrown.
  for (const char* algo : {"nlopt:LN_COBYLA", "nlopt:LN_BOBYQA"}) {
    const OptimizeResult r = run(s, algo, 30, 2);
    EXPECT_FALSE(r.found) << algo;
    EXPECT_FALSE(r.best_of_failed.has_value());
    for (const auto& st : r.starts) {
      EXPECT_TRUE(st.failed);
      EXPECT_EQ(st.solve.status, "STOPPED_NON_FINITE");
      EXPECT_NE(st.error.find("non_finite_metric"), std::string::npos) << st.error;
    }
    for (const auto& st : r.starts)
      for (const auto& q : st.history) {
        if (q.design_feasible) {
          EXPECT_EQ(failure_reason(q), "non_finite_metric");
        }
      }
  }
}

TEST(Faults, AStartWhoseSolverFailsIsMarkedFailedAndNeverGivesTheBest) {
  // Every point but the starts throws: SLSQP can take no step and ends with an error status
  // (ROUNDOFF_LIMITED).
  ProblemSpec s = spec_for();
  const auto starts = start_points(s, 2, 1);
  RunContext ctx;
  ctx.before_evaluation = [starts](const std::vector<double>& x) {
    for (const auto& p : starts) {
      bool same = true;
      for (std::size_t j = 0; j < x.size(); ++j) same = same && std::abs(x[j] - p[j]) < 1e-9;
      if (same) return;
    }
    throw std::runtime_error("no step possible");
  };
  const OptimizeResult r = run(s, "nlopt:LD_SLSQP", 300, 2, ctx);
  bool any_feasible = false;
  for (const auto& st : r.starts) {
    SCOPED_TRACE("start " + std::to_string(st.index) + ": " + st.solve.status);
    EXPECT_TRUE(st.failed);
    EXPECT_FALSE(st.solve.success);
    for (const auto& p : st.history) any_feasible = any_feasible || p.feasible;
  }
  ASSERT_TRUE(any_feasible) << "the design block's start point is feasible";
  EXPECT_FALSE(r.found);  // no best from a failed start
  ASSERT_TRUE(r.best_of_failed.has_value());
  EXPECT_TRUE(r.best_of_failed->feasible);
  EXPECT_GE(r.best_of_failed_start, 0);
}

TEST(Faults, AStopRequestInterruptsEveryTaskWithoutMarkingItFinishedOrFailed) {
  ProblemSpec s = spec_for();
  auto journal = std::make_shared<MemoryJournal>();
  RunContext ctx = RunContext::recording_to(*journal);
  std::atomic<int> calls{0};
  ctx.before_evaluation = [&](const std::vector<double>&) {
    if (++calls == 40) journal->stop = true;  // after a few evaluations
  };
  SolverOptions o;
  o.algorithm = "nlopt:LN_COBYLA";
  o.max_evals = 500;
  MultiStartOptions ms;
  ms.starts = 3;
  ms.threads = 1;
  const OptimizeResult r = optimize(s, o, ms, ctx);
  EXPECT_TRUE(r.interrupted);
  std::size_t interrupted = 0;
  for (const auto& st : r.starts) {
    if (!st.interrupted) continue;
    ++interrupted;
    EXPECT_FALSE(st.failed);
    EXPECT_FALSE(journal->done.count(st.task)) << st.task;
  }
  EXPECT_EQ(interrupted, 3u);  // one thread: the first start stops, the others never begin
  // A Pareto method stops the same way: run_pareto throws Interrupted.
  journal->stop = true;
  DesignMultiObjective mo(s, {{"rms_torque_Nm", false}, {"mean_inverse_cond", true}}, o, 1, ctx);
  ParetoOptions po;
  po.points = 3;
  EXPECT_THROW(run_pareto(mo, po), Interrupted);
  po.method = "nsga2";
  po.points = 8;
  po.generations = 2;
  EXPECT_THROW(run_pareto(mo, po), Interrupted);
}

TEST(Faults, DesignsAtTheEdgesOfTheirRangesGiveResultsOrReasonsNeverNaN) {
  ProblemSpec s = spec_for();
  s.variables.clear();
  s.constraints.clear();
  std::size_t feasible = 0, infeasible = 0;
  for (const DesignKey& k : design_keys()) {
    if (k.index > 3) continue;  // the four angles
    const double span = k.hi - k.lo;
    for (double rel : {1e-12, 1e-6, 1e-3, 0.5, 1 - 1e-3, 1 - 1e-6, 1 - 1e-12}) {
      ProblemSpec e = s;
      e.variables = {{std::string(k.key), k.lo + 1e-13 * span, k.hi - 1e-13 * span}};
      const double x = k.lo + rel * span;
      set_design_key(e.base, k.key, x);
      SCOPED_TRACE(std::string(k.key) + " = " + std::to_string(x));
      const PointEval p = evaluate_point(e, {x});
      if (p.design_feasible) {
        ++feasible;
        EXPECT_TRUE(all_finite(p.metrics));
        EXPECT_TRUE(std::isfinite(p.objective));
      } else {
        ++infeasible;
        EXPECT_NE(p.infeasibility.reason, Reason::None) << p.fault;
        EXPECT_TRUE(std::isfinite(p.infeasibility.t));
        EXPECT_TRUE(std::isnan(p.objective));
      }
      EXPECT_TRUE(p.fault.empty()) << p.fault;
    }
  }
  EXPECT_GT(feasible, 0u);
  EXPECT_GT(infeasible, 0u);  // the edges are degenerate: alpha -> 0 cannot reach the poses
}

TEST(Faults, DesignsApproachingASingularityStayFiniteUntilTheyAreInfeasible) {
  // gamma -> 0: the platform's axes close up; the parallel measure falls to zero. The metrics
  // stay finite on the way, and the condition number grows, until the design is reported.
  ProblemSpec s = spec_for();
  s.variables = {{"gamma_deg", 1e-9, 89}};
  s.constraints.clear();
  s.objective = "max_cond";
  double last_cond = 0;
  bool reported = false;
  for (double g : {30.0, 10.0, 3.0, 1.0, 0.3, 0.1, 0.01, 1e-3, 1e-5, 1e-8}) {
    SCOPED_TRACE("gamma_deg = " + std::to_string(g));
    set_design_key(s.base, "gamma_deg", g);
    const PointEval p = evaluate_point(s, {g});
    EXPECT_TRUE(p.fault.empty()) << p.fault;
    if (!p.design_feasible) {
      reported = true;
      EXPECT_TRUE(p.infeasibility.reason == Reason::ParallelSingularity ||
                  p.infeasibility.reason == Reason::SerialSingularity ||
                  p.infeasibility.reason == Reason::NoIkRoot)
          << to_string(p.infeasibility.reason);
      break;
    }
    EXPECT_TRUE(all_finite(p.metrics));
    EXPECT_GE(p.metrics.max_cond, last_cond * (1 - 1e-9));
    last_cond = p.metrics.max_cond;
  }
  EXPECT_TRUE(reported) << "gamma = 1e-8 deg must be reported singular";
}

}  // namespace
}  // namespace spm::optim
