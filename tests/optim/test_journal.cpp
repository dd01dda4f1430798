// The optimizers' use of a journal: a stopped multi-start resumed from it computes nothing it
// computed before, not even a gradient-based solver's steps, and ends exactly where an
// uninterrupted run ends.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>

#include "memory_journal.hpp"
#include "paper_problem.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/paper.hpp"

namespace spm::optim {
namespace {

using test::MemoryJournal;

TEST(Journal, AStoppedMultiStartResumesWithoutComputingAnythingAgain) {
  ProblemSpec s = optim::test::paper_problem();
  s.variables.pop_back();          // three angles
  s.objective = "peak_torque_Nm";  // epigraph form: per-sample rows and their derivatives
  s.constraints = {{"serial_margin", 0.1, std::nullopt}};
  for (const char* algo : {"nlopt:LD_SLSQP", "ipopt", "nlopt:LN_COBYLA"}) {
    SCOPED_TRACE(algo);
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 60;
    MultiStartOptions ms;
    ms.starts = 3;
    ms.threads = 1;
    ms.seed = 5;
    int computed = 0;
    // Uninterrupted.
    MemoryJournal first;
    RunContext ctx = RunContext::recording_to(first);
    ctx.before_evaluation = [&](const std::vector<double>&) { ++computed; };
    const OptimizeResult full = optimize(s, o, ms, ctx);
    const int c_full = computed;
    // Stopped after 50 model computations (the reference point's first), then resumed.
    auto journal = std::make_shared<MemoryJournal>();
    ctx = RunContext::recording_to(*journal);
    computed = 0;
    ctx.before_evaluation = [&](const std::vector<double>&) {
      if (++computed == 50) journal->stop = true;
    };
    const OptimizeResult stopped = optimize(s, o, ms, ctx);
    ASSERT_TRUE(stopped.interrupted);
    const int c_stopped = computed;
    journal->stop = false;
    computed = 0;
    ctx.before_evaluation = [&](const std::vector<double>&) { ++computed; };
    const OptimizeResult resumed = optimize(s, o, ms, ctx);
    EXPECT_FALSE(resumed.interrupted);
    // Every point computed before is taken from the journal, the reference too (the design
    // block's point: start 0 recorded it).
    EXPECT_EQ(computed, c_full - c_stopped);
    if (std::strcmp(algo, "nlopt:LN_COBYLA") != 0) {
      EXPECT_GT(journal->replayed["values"], 0);
      EXPECT_GT(journal->replayed["gradient"], 0);
    }
    // And the outcome is the uninterrupted one, bit for bit.
    ASSERT_EQ(resumed.starts.size(), full.starts.size());
    for (std::size_t k = 0; k < full.starts.size(); ++k) {
      const StartResult &a = full.starts[k], &b = resumed.starts[k];
      EXPECT_EQ(a.solve.status, b.solve.status);
      EXPECT_EQ(a.x_end, b.x_end);
      ASSERT_EQ(a.history.size(), b.history.size()) << "start " << k;
      for (std::size_t i = 0; i < a.history.size(); ++i) {
        EXPECT_EQ(a.history[i].x, b.history[i].x);
        const double fa = a.history[i].objective, fb = b.history[i].objective;
        EXPECT_TRUE(fa == fb || (std::isnan(fa) && std::isnan(fb))) << fa << " vs " << fb;
      }
    }
    EXPECT_EQ(full.best.x, resumed.best.x);
    EXPECT_EQ(full.best.objective, resumed.best.objective);
  }
}

}  // namespace
}  // namespace spm::optim
