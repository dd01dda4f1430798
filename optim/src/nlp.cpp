#include "spm/optim/nlp.hpp"

#include <stdexcept>

namespace spm::optim {

SolveResult solve_nlopt(NlpProblem& p, const std::vector<double>& z0, const SolverOptions& opts);
SolveResult solve_ipopt(NlpProblem& p, const std::vector<double>& z0, const SolverOptions& opts);

const std::vector<AlgorithmInfo>& algorithms() {
  static const std::vector<AlgorithmInfo> a = {
      {"nlopt:LN_COBYLA", false, false, true},
      {"nlopt:LN_BOBYQA", false, false, false},
      {"nlopt:LN_SBPLX", false, false, false},
      {"nlopt:LN_NELDERMEAD", false, false, false},
      {"nlopt:GN_ISRES", false, true, true},
      {"nlopt:GN_DIRECT_L", false, true, false},
      {"nlopt:GN_CRS2_LM", false, true, false},
      {"nlopt:LD_SLSQP", true, false, true},
      {"nlopt:LD_MMA", true, false, true},
      {"nlopt:LD_LBFGS", true, false, false},
      {"ipopt", true, false, true},
  };
  return a;
}

const AlgorithmInfo* find_algorithm(const std::string& name) {
  for (const auto& a : algorithms())
    if (a.name == name) return &a;
  return nullptr;
}

SolveResult solve(NlpProblem& p, const std::vector<double>& z0, const SolverOptions& opts) {
  const AlgorithmInfo* a = find_algorithm(opts.algorithm);
  if (!a) throw std::invalid_argument("unknown algorithm " + opts.algorithm);
  if (static_cast<int>(z0.size()) != p.n())
    throw std::invalid_argument("start point has the wrong size");
  return a->name == "ipopt" ? solve_ipopt(p, z0, opts) : solve_nlopt(p, z0, opts);
}

}  // namespace spm::optim
