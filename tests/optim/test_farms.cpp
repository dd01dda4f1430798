// The farms an MPI job spreads its starts and subproblems with, in one process (so that the
// sanitizer builds check them too; tests/mpi runs them over ranks): each task runs against a
// journal of its own (CapturingJournal), its writes go into the study's journal, and
// optimize() and the Pareto methods take the tasks from there. The results must be those of
// a run without a farm, to the last bit, and nothing may count as resumed.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "memory_journal.hpp"
#include "paper_problem.hpp"
#include "spm/optim/capture.hpp"
#include "spm/optim/design_pareto.hpp"
#include "spm/optim/multistart.hpp"

namespace spm::optim {
namespace {

using test::MemoryJournal;

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

void expect_same_history(const std::vector<PointEval>& a, const std::vector<PointEval>& b,
                         const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x, b[i].x) << what << ", evaluation " << i;
    EXPECT_TRUE(same(a[i].objective, b[i].objective)) << what << ", evaluation " << i;
    EXPECT_EQ(a[i].feasible, b[i].feasible) << what << ", evaluation " << i;
    EXPECT_TRUE(same(a[i].metrics.rms_torque_Nm, b[i].metrics.rms_torque_Nm)) << what;
  }
}

TEST(Farms, StartsRunElsewhereAreTheStartsOfOneProcess) {
  ProblemSpec s = test::paper_problem();
  s.variables.pop_back();
  s.objective = "peak_torque_Nm";
  s.constraints = {{"serial_margin", 0.1, std::nullopt}};
  for (const char* algo : {"nlopt:LN_COBYLA", "nlopt:LD_SLSQP", "ipopt"}) {
    SCOPED_TRACE(algo);
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 40;
    MultiStartOptions ms;
    ms.starts = 3;
    ms.threads = 1;
    ms.seed = 7;
    MemoryJournal plain_journal;
    const OptimizeResult plain = optimize(s, o, ms, RunContext::recording_to(plain_journal));
    // The farm: every start on a runner of its own ("another rank") against a capturing
    // journal, its writes then written into the study's journal.
    MemoryJournal journal;
    RunContext ctx = RunContext::recording_to(journal);
    int computed = 0;  // model evaluations in this process (the farm's runners have their own)
    ctx.before_evaluation = [&](const std::vector<double>&) { ++computed; };
    std::size_t farmed = 0, writes = 0;
    const StartFarm farm = [&](const std::vector<std::size_t>& todo, const PointEval& reference) {
      EXPECT_EQ(reference.x, plain.reference.x);
      for (std::size_t k : todo) {
        CapturingJournal capture;
        StartRunner elsewhere(s, o, ms, RunContext::recording_to(capture));
        elsewhere.run(k);
        JournalWrites w = capture.take();
        EXPECT_EQ(w.finished.size(), 1u);
        writes += w.evaluations.size();
        w.write_to(journal);
        ++farmed;
      }
    };
    const OptimizeResult r = optimize(s, o, ms, ctx, farm);
    EXPECT_EQ(farmed, 3u);
    // optimize() computed the design block's point only: every start came from the journal.
    EXPECT_EQ(computed, 1);
    EXPECT_EQ(r.resumed_starts, 0u);  // run elsewhere in this run: not resumed
    EXPECT_EQ(writes, plain.evaluations);
    ASSERT_EQ(r.starts.size(), plain.starts.size());
    for (std::size_t k = 0; k < r.starts.size(); ++k) {
      EXPECT_EQ(r.starts[k].solve.status, plain.starts[k].solve.status);
      EXPECT_EQ(r.starts[k].x_end, plain.starts[k].x_end);
      EXPECT_EQ(r.starts[k].solve.gradient_evals, plain.starts[k].solve.gradient_evals);
      expect_same_history(r.starts[k].history, plain.starts[k].history,
                          "start " + std::to_string(k));
    }
    EXPECT_EQ(r.best_start, plain.best_start);
    EXPECT_EQ(r.best.x, plain.best.x);
  }
}

TEST(Farms, SubproblemsSolvedElsewhereAreTheSubproblemsOfOneProcess) {
  ProblemSpec s = test::paper_problem();
  s.variables.pop_back();
  s.constraints = {{"serial_margin", 0.1, std::nullopt}};
  const std::vector<ObjectiveSpec> objectives = {{"peak_torque_Nm", false},
                                                 {"mean_inverse_cond", true}};
  for (const char* algo : {"nlopt:LN_COBYLA", "ipopt"}) {
    SCOPED_TRACE(algo);
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 25;
    ParetoOptions po;
    po.method = "nnc";
    po.points = 4;
    po.threads = 1;
    MemoryJournal plain_journal;
    DesignMultiObjective plain_problem(s, objectives, o, 1,
                                       RunContext::recording_to(plain_journal).nested("m/"));
    const ParetoRun plain = run_pareto(plain_problem, po);
    MemoryJournal journal;
    DesignMultiObjective problem(s, objectives, o, 1,
                                 RunContext::recording_to(journal).nested("m/"));
    std::size_t farmed = 0;
    problem.set_solve_farm([&](const std::vector<SolveTask>& tasks,
                               const std::vector<std::size_t>& todo,
                               const std::function<void()>& solved) {
      for (std::size_t k : todo) {
        CapturingJournal capture;
        DesignMultiObjective elsewhere(s, objectives, o, 1,
                                       RunContext::recording_to(capture).nested("m/"));
        elsewhere.solve(tasks[k].s, tasks[k].start, tasks[k].extra_starts, tasks[k].seed);
        capture.take().write_to(journal);
        ++farmed;
        if (solved) solved();
      }
    });
    const ParetoRun r = run_pareto(problem, po);
    EXPECT_EQ(farmed, 2u * 2u + 4u);  // two anchors of two solves each, four subproblems
    EXPECT_EQ(r.solutions, plain.solutions);
    EXPECT_EQ(r.gradient_evaluations, plain.gradient_evaluations);
    EXPECT_EQ(r.unrecorded_evaluations, plain.unrecorded_evaluations);
    EXPECT_EQ(problem.solver_runs(), plain_problem.solver_runs());
    ASSERT_EQ(r.candidates.size(), plain.candidates.size());
    for (std::size_t i = 0; i < r.candidates.size(); ++i) {
      EXPECT_EQ(r.candidates[i].x, plain.candidates[i].x) << i;
      for (std::size_t j = 0; j < 2; ++j)
        EXPECT_TRUE(same(r.candidates[i].f[j], plain.candidates[i].f[j])) << i;
      EXPECT_EQ(r.candidates[i].subproblem, plain.candidates[i].subproblem) << i;
    }
  }
}

}  // namespace
}  // namespace spm::optim
