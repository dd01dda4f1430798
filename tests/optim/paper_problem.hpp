// The paper's problem for the optim tests: its design and trajectory (sampled every 0.05 s) with
// the four angles free in the default study's bounds (configs/paper_pareto.json).
#pragma once

#include <memory>
#include <vector>

#include "spm/optim/problem.hpp"
#include "spm/paper.hpp"

namespace spm::optim::test {

/// No objective and no constraint yet: each test sets its own.
inline ProblemSpec paper_problem() {
  ProblemSpec s;
  s.base = paper_design();
  s.samples = std::make_shared<const std::vector<PoseSample>>(
      sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.05}));
  s.variables = {{"alpha1_deg", 45, 120},
                 {"alpha2_deg", 45, 120},
                 {"beta_deg", 15, 80},
                 {"gamma_deg", 15, 80}};
  return s;
}

}  // namespace spm::optim::test
