// A generic nonlinear program and the solvers that take it: NLopt's algorithms and Ipopt.
//   minimize f(z)  subject to  g_lo <= g(z) <= g_hi,  z_lo <= z <= z_hi
// No exception crosses a solver callback: the adapters catch, stop the solver, and rethrow
// after it returns (as NLopt's own C++ wrapper does).
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "spm/validation.hpp"

namespace spm::optim {

/// A value or derivative that is NaN or infinite where the problem said the point could be
/// evaluated: never handed to a solver. The adapters stop the solver and rethrow it after; the
/// caller (multistart) ends that solve as failed with this message.
class NonFiniteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class NlpProblem {
 public:
  virtual ~NlpProblem() = default;
  virtual int n() const = 0;
  virtual int m() const = 0;
  virtual void bounds(double* z_lo, double* z_hi) const = 0;
  /// +-infinity for a one-sided row; g_lo == g_hi for an equality.
  virtual void constraint_bounds(double* g_lo, double* g_hi) const = 0;
  /// f and g at z; false when the point cannot be evaluated (the solver then backs off or is
  /// given a penalty). Must not throw through a solver; the adapters guard it anyway.
  virtual bool eval(const double* z, double& f, double* g) = 0;
  /// grad f (n) and the Jacobian of g, row-major (m x n). False as for eval.
  virtual bool gradient(const double* z, double* grad_f, double* jac_g) = 0;
  /// NLopt only: the objective reported where eval fails (a large finite penalty; the
  /// constraints are then reported violated by `violation()`).
  virtual double penalty() const { return 1e4; }
  virtual double violation() const { return 1.0; }
  /// True once the problem's own evaluation budget is spent (eval then returns false without
  /// evaluating): the adapters stop the solver as at their own cap (MAXEVAL_REACHED).
  virtual bool capped() const { return false; }
  /// Whether row r of g may depend on z_j: the Jacobian's structural nonzeros, given to Ipopt
  /// (a superset of the entries that can be nonzero). Every pair by default.
  virtual bool depends(int r, int j) const {
    (void)r, (void)j;
    return true;
  }
  /// Row r's place in a semi-infinite family (one row per sample of a trajectory, in sample
  /// order `index`): such rows may be left out of a solve while they are far from active (the
  /// exchange: optim/src/exchange.hpp). -1: an ordinary row, always given to the solver.
  virtual int row_family(int r, std::size_t& index) const {
    (void)r;
    index = 0;
    return -1;
  }
};

using OptionValue = std::variant<double, long long, std::string>;

/// NLopt's own settings (docs/CONFIG.md, "algorithm"): used when the algorithm is "nlopt:*".
struct NloptSettings {
  double xtol_rel = 1e-6;  ///< nlopt_set_xtol_rel, in [0, 1]
  double ftol_rel = 0;     ///< nlopt_set_ftol_rel, in [0, 1] (0: off)
  int population = 0;      ///< nlopt_set_population, >= 0 (0: NLopt's default)
  std::uint64_t seed = 1;  ///< nlopt_srand (set in the thread that solves)
  /// The derivative-free algorithms' first step, as a share of each bounded variable's range,
  /// in [0, 1] (nlopt_set_initial_step); 0: NLopt's choice (a quarter of the range, but 0.75
  /// times the distance to a bound near one, which all but freezes a variable a rounding error
  /// away from its bound). A small one suits a start near the answer.
  double initial_step = 0;
};

/// Ipopt's own settings (docs/CONFIG.md, "algorithm"): used when the algorithm is "ipopt".
struct IpoptSettings {
  static constexpr int kMaxPrintLevel = 5;  ///< Ipopt 3.11 crashes above 5 in restoration output
  double tol = 1e-8;                        ///< Ipopt tol, in (0, 1]
  int max_iter = 3000;                      ///< Ipopt max_iter, >= 0
  /// Ipopt hessian_approximation: only "limited-memory" (the problems give no Hessian).
  std::string hessian_approximation = "limited-memory";
  int print_level = 0;  ///< Ipopt print_level, in [0, kMaxPrintLevel]
};

/// What the solver was asked: the options every solver takes, and each solver's own settings
/// in a struct of its own (the other solver's are not read).
struct SolverOptions {
  static constexpr int kMaxEvals = 100000000;
  std::string algorithm = "nlopt:LN_COBYLA";  ///< "nlopt:<NAME>" or "ipopt" (see algorithms())
  int max_evals = 1000;  ///< hard cap on objective evaluations (NLopt maxeval; Ipopt stops too)
  double maxtime = 0;    ///< s, NLopt maxtime / Ipopt max_cpu_time (0: off)
  /// Solve over an active set of the per-sample rows (the exchange: Ipopt and NLopt's LD_MMA)
  /// instead of all of them; false: every row in every iteration (the reference).
  bool exchange = true;
  /// The exchange: each solve keeps the rows earlier answers violated most (the peaks of the
  /// violation), each family's local maxima over the samples and its rows within this of the
  /// family's largest violation. 0: the maxima alone (a wider band keeps many near-active rows of a
  /// fine trajectory, and costs more per iteration than the rounds it saves).
  double exchange_keep = 0;
  NloptSettings nlopt;
  IpoptSettings ipopt;
  /// Passed through by name: NLopt algorithm parameters (nlopt_set_param) or Ipopt options
  /// (each checked by Ipopt's option table).
  std::vector<std::pair<std::string, OptionValue>> extra;

  bool is_ipopt() const { return algorithm == "ipopt"; }
  /// Every problem, each with its field ("algorithm", "max_evals", "nlopt.xtol_rel",
  /// "ipopt.tol", "extra/<name>", ...). solve() calls it and throws on any.
  std::vector<FieldIssue> validate() const;
};

struct AlgorithmInfo {
  std::string name;          ///< "nlopt:LN_COBYLA", "ipopt"
  bool gradient = false;     ///< uses derivatives
  bool global = false;       ///< global search (needs finite bounds)
  bool constraints = false;  ///< takes nonlinear constraints natively (else through AUGLAG)
};
/// Every algorithm spmopt offers.
const std::vector<AlgorithmInfo>& algorithms();
const AlgorithmInfo* find_algorithm(const std::string& name);

struct SolveResult {
  std::vector<double> z;  ///< the solver's final point
  double f = std::numeric_limits<double>::quiet_NaN();
  std::string status;    ///< the solver's own status name, e.g. "XTOL_REACHED", "Solve_Succeeded"
  bool success = false;  ///< the status is a success (converged or stopped by a limit)
  std::string used;      ///< what ran, e.g. "NLOPT_AUGLAG + LN_BOBYQA"
  int evals = 0, gradient_evals = 0;
  double seconds = 0;
  /// The exchange: solves run (1 without it), rows in the last one, rows of the problem.
  int rounds = 0, rows_kept = 0, rows_total = 0;
  /// False when the exchange ended (by a limit, an error or a stop) before its answer was
  /// checked on every row and that answer could not be checked or violates a row left out. The
  /// studies judge every end point on the whole trajectory anyway (multistart re-evaluates it).
  bool rows_verified = true;
};

/// Whether Ipopt takes option `name` with value `v` (checked on a fresh, silent application).
std::optional<std::string> check_ipopt_option(const std::string& name, const OptionValue& v);

/// Solves `p` from z0 with `opts.algorithm`. Throws std::invalid_argument when
/// `opts.validate()` finds a problem; rethrows whatever an evaluation threw.
SolveResult solve(NlpProblem& p, const std::vector<double>& z0, const SolverOptions& opts);

}  // namespace spm::optim
