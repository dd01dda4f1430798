#include "spm/optim/nlp.hpp"

#include <cmath>
#include <limits>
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

std::vector<FieldIssue> SolverOptions::validate() const {
  std::vector<FieldIssue> e;
  auto range = [&](const char* field, double v, const ValueRange& r) {
    if (!r.contains(v)) e.push_back({field, out_of_range_message(format_number(v), r), r});
  };
  auto integer = [&](const char* field, long long v, long long lo, long long hi) {
    check_integer(e, field, v, lo, hi);
  };
  if (!find_algorithm(algorithm))
    e.push_back({"algorithm", "unknown algorithm \"" + algorithm + "\""});
  integer("max_evals", max_evals, 1, kMaxEvals);
  range("maxtime", maxtime, {0, std::numeric_limits<double>::infinity()});
  range("exchange_keep", exchange_keep, {0, std::numeric_limits<double>::infinity()});
  if (is_ipopt()) {
    range("ipopt.tol", ipopt.tol, {0, 1, true, false});
    integer("ipopt.max_iter", ipopt.max_iter, 0, kMaxEvals);
    if (ipopt.hessian_approximation != "limited-memory")
      e.push_back({"ipopt.hessian_approximation",
                   "\"" + ipopt.hessian_approximation +
                       "\" is not available: expected \"limited-memory\" (the problems give no "
                       "Hessian)"});
    integer("ipopt.print_level", ipopt.print_level, 0, IpoptSettings::kMaxPrintLevel);
  } else {
    range("nlopt.xtol_rel", nlopt.xtol_rel, {0, 1});
    range("nlopt.initial_step", nlopt.initial_step, {0, 1});
    range("nlopt.ftol_rel", nlopt.ftol_rel, {0, 1});
    integer("nlopt.population", nlopt.population, 0, 1000000);
  }
  for (const auto& [name, v] : extra) {
    const std::string at = "extra/" + name;
    if (const double* d = std::get_if<double>(&v); d && !std::isfinite(*d))
      e.push_back({at, format_number(*d) + " is not a finite number"});
    else if (is_ipopt()) {
      if (const auto why = check_ipopt_option(name, v)) e.push_back({at, *why});
    } else if (std::holds_alternative<std::string>(v)) {
      e.push_back({at, "an NLopt parameter must be a number"});
    }
  }
  return e;
}

SolveResult solve(NlpProblem& p, const std::vector<double>& z0, const SolverOptions& opts) {
  throw_if_invalid(opts.validate(), "solver options");
  const AlgorithmInfo* a = find_algorithm(opts.algorithm);
  if (static_cast<int>(z0.size()) != p.n())
    throw std::invalid_argument("start point has the wrong size");
  return a->name == "ipopt" ? solve_ipopt(p, z0, opts) : solve_nlopt(p, z0, opts);
}

}  // namespace spm::optim
