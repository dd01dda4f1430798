// The solver layer on problems with known optima, through both back ends.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "spm/optim/nlp.hpp"

namespace spm::optim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Rosenbrock in 2-D on [-2, 2]^2, minimum 0 at (1, 1).
class Rosenbrock : public NlpProblem {
 public:
  int n() const override { return 2; }
  int m() const override { return 0; }
  void bounds(double* lo, double* hi) const override {
    lo[0] = lo[1] = -2;
    hi[0] = hi[1] = 2;
  }
  void constraint_bounds(double*, double*) const override {}
  bool eval(const double* z, double& f, double*) override {
    f = 100 * std::pow(z[1] - z[0] * z[0], 2) + std::pow(1 - z[0], 2);
    return true;
  }
  bool gradient(const double* z, double* g, double*) override {
    g[0] = -400 * z[0] * (z[1] - z[0] * z[0]) - 2 * (1 - z[0]);
    g[1] = 200 * (z[1] - z[0] * z[0]);
    return true;
  }
};

/// Hock-Schittkowski 71: min x1 x4 (x1 + x2 + x3) + x3 s.t. x1 x2 x3 x4 >= 25,
/// sum x^2 = 40, 1 <= x <= 5; optimum f* = 17.0140173 at (1, 4.7429996, 3.8211500, 1.3794082).
class HS071 : public NlpProblem {
 public:
  int n() const override { return 4; }
  int m() const override { return 2; }
  void bounds(double* lo, double* hi) const override {
    for (int j = 0; j < 4; ++j) {
      lo[j] = 1;
      hi[j] = 5;
    }
  }
  void constraint_bounds(double* lo, double* hi) const override {
    lo[0] = 25;
    hi[0] = kInf;
    lo[1] = hi[1] = 40;
  }
  bool eval(const double* x, double& f, double* g) override {
    f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
    g[0] = x[0] * x[1] * x[2] * x[3];
    g[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
    return true;
  }
  bool gradient(const double* x, double* gf, double* J) override {
    gf[0] = x[3] * (2 * x[0] + x[1] + x[2]);
    gf[1] = x[0] * x[3];
    gf[2] = x[0] * x[3] + 1;
    gf[3] = x[0] * (x[0] + x[1] + x[2]);
    J[0] = x[1] * x[2] * x[3];
    J[1] = x[0] * x[2] * x[3];
    J[2] = x[0] * x[1] * x[3];
    J[3] = x[0] * x[1] * x[2];
    for (int j = 0; j < 4; ++j) J[4 + j] = 2 * x[j];
    return true;
  }
};

const double kHsF = 17.0140173;
const double kHsX[4] = {1.0, 4.7429996, 3.8211500, 1.3794082};

TEST(Solvers, RosenbrockThroughBothBackEnds) {
  for (const char* algo : {"ipopt", "nlopt:LD_SLSQP", "nlopt:LD_MMA", "nlopt:LD_LBFGS",
                           "nlopt:LN_BOBYQA", "nlopt:LN_SBPLX", "nlopt:LN_COBYLA"}) {
    Rosenbrock p;
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 20000;
    o.nlopt.xtol_rel = 1e-10;
    o.ipopt.tol = 1e-12;
    const SolveResult r = solve(p, {-1.2, 1.0}, o);
    EXPECT_TRUE(r.success) << algo << " " << r.status;
    // Tolerance: the solvers stop on their own criteria; 1e-4 in x is well inside them all.
    EXPECT_NEAR(r.z[0], 1.0, 1e-4) << algo << " " << r.status;
    EXPECT_NEAR(r.z[1], 1.0, 2e-4) << algo;
    EXPECT_LT(r.f, 1e-7) << algo;
    EXPECT_GT(r.evals, 0);
  }
}

TEST(Solvers, HS071ThroughBothBackEnds) {
  // (LD_MMA takes no equality constraints; through AUGLAG_EQ it stalls on this one at f = 16.90,
  // slightly infeasible: not a method for equality-constrained problems, so not asked here.)
  for (const char* algo : {"ipopt", "nlopt:LD_SLSQP", "nlopt:LN_COBYLA", "nlopt:LN_BOBYQA"}) {
    HS071 p;
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 20000;
    o.nlopt.xtol_rel = 1e-10;
    o.ipopt.tol = 1e-10;
    const SolveResult r = solve(p, {1, 5, 5, 1}, o);
    EXPECT_TRUE(r.success) << algo << " " << r.status;
    // Constraint tolerances differ (NLopt 1e-8 absolute, AUGLAG's penalty): 1e-4 relative.
    EXPECT_NEAR(r.f, kHsF, 1e-4 * kHsF) << algo << " " << r.status << " (" << r.used << ")";
    // Through AUGLAG's penalty (BOBYQA takes no constraints) f is found to 1e-4 but x moves
    // along the flat equality manifold: x is checked for the native solvers.
    if (r.used.find("AUGLAG") == std::string::npos) {
      for (int j = 0; j < 4; ++j) EXPECT_NEAR(r.z[j], kHsX[j], 1e-3) << algo << " x" << j;
    }
  }
}

TEST(Solvers, GlobalAlgorithmsFindTheRosenbrockValley) {
  for (const char* algo : {"nlopt:GN_ISRES", "nlopt:GN_DIRECT_L", "nlopt:GN_CRS2_LM"}) {
    Rosenbrock p;
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 20000;
    o.nlopt.seed = 7;
    const SolveResult r = solve(p, {-1.2, 1.0}, o);
    EXPECT_LT(r.f, 1e-2) << algo << " " << r.status;
    EXPECT_LE(r.evals, 20000);
  }
}

TEST(Solvers, EvaluationCapIsHard) {
  Rosenbrock p;
  SolverOptions o;
  o.algorithm = "ipopt";
  o.max_evals = 7;
  const SolveResult r = solve(p, {-1.2, 1.0}, o);
  EXPECT_LE(r.evals, 7);
  o.algorithm = "nlopt:LN_COBYLA";
  EXPECT_LE(solve(p, {-1.2, 1.0}, o).evals, 7);
}

/// Throws from its evaluation: the exception must come out of solve(), not crash a solver.
class Throwing : public Rosenbrock {
 public:
  bool eval(const double* z, double& f, double* g) override {
    if (++calls == 3) throw std::runtime_error("boom");
    return Rosenbrock::eval(z, f, g);
  }
  int calls = 0;
};

TEST(Solvers, ExceptionsDoNotCrossCallbacksButAreRethrown) {
  for (const char* algo : {"ipopt", "nlopt:LN_COBYLA", "nlopt:LD_SLSQP"}) {
    Throwing p;
    SolverOptions o;
    o.algorithm = algo;
    EXPECT_THROW(solve(p, {-1.2, 1.0}, o), std::runtime_error) << algo;
  }
}

/// Undefined where x0 > 1.5: Ipopt backs off (eval returns false), NLopt sees a penalty.
class HoleyRosenbrock : public Rosenbrock {
 public:
  bool eval(const double* z, double& f, double* g) override {
    if (z[0] > 1.5) return false;
    return Rosenbrock::eval(z, f, g);
  }
};

TEST(Solvers, UndefinedRegionsAreAvoided) {
  for (const char* algo : {"ipopt", "nlopt:LN_COBYLA", "nlopt:LN_BOBYQA"}) {
    HoleyRosenbrock p;
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 5000;
    const SolveResult r = solve(p, {-1.2, 1.0}, o);
    // COBYLA's linear models crawl along the valley: 1e-2 within 5000 evaluations.
    EXPECT_NEAR(r.z[0], 1.0, 1e-2) << algo << " " << r.status;
    EXPECT_LE(r.z[0], 1.5);
    EXPECT_TRUE(std::isfinite(r.f));
  }
}

TEST(Solvers, UnknownAlgorithmAndBadOptionsAreErrors) {
  Rosenbrock p;
  SolverOptions o;
  o.algorithm = "nlopt:LN_FOO";
  EXPECT_THROW(solve(p, {0, 0}, o), std::invalid_argument);
  o.algorithm = "ipopt";
  o.ipopt.hessian_approximation = "exact";
  EXPECT_THROW(solve(p, {0, 0}, o), std::invalid_argument);
  o.ipopt.hessian_approximation = "limited-memory";
  o.extra = {{"no_such_option", 1.0}};
  EXPECT_THROW(solve(p, {0, 0}, o), std::invalid_argument);
}

/// The fields of every issue validate() finds.
std::vector<std::string> issue_fields(const SolverOptions& o) {
  std::vector<std::string> f;
  for (const FieldIssue& i : o.validate()) f.push_back(i.field);
  return f;
}

TEST(Solvers, OptionsValidateEachSolversOwnSettingsAndNameTheField) {
  SolverOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.max_evals = 0;
  o.maxtime = -1;
  o.nlopt.xtol_rel = 2;
  o.nlopt.ftol_rel = std::nan("");
  o.nlopt.population = -1;
  o.ipopt.tol = 0;  // not read for an NLopt algorithm
  o.extra = {{"inner_maxeval", std::string("ten")}};
  EXPECT_EQ(issue_fields(o),
            (std::vector<std::string>{"max_evals", "maxtime", "nlopt.xtol_rel", "nlopt.ftol_rel",
                                      "nlopt.population", "extra/inner_maxeval"}));
  // A range issue carries its range, for a caller that states it in its own units.
  const auto issues = o.validate();
  ASSERT_TRUE(issues[2].range.has_value());
  EXPECT_EQ(issues[2].range->hi, 1.0);
  Rosenbrock p;
  EXPECT_THROW(solve(p, {0, 0}, o), std::invalid_argument);

  SolverOptions i;
  i.algorithm = "ipopt";
  i.nlopt.xtol_rel = 5;  // not read for Ipopt
  i.ipopt.tol = 0;
  i.ipopt.max_iter = -1;
  i.ipopt.hessian_approximation = "exact";
  i.ipopt.print_level = IpoptSettings::kMaxPrintLevel + 1;
  i.extra = {{"mu_strategy", std::string("adaptive")}, {"no_such_option", 1.0}};
  EXPECT_EQ(issue_fields(i),
            (std::vector<std::string>{"ipopt.tol", "ipopt.max_iter", "ipopt.hessian_approximation",
                                      "ipopt.print_level", "extra/no_such_option"}));
  i.algorithm = "nlopt:LN_FOO";
  EXPECT_EQ(issue_fields(i).front(), "algorithm");
}

/// Rosenbrock whose value (or gradient, or first constraint) turns NaN or infinite once the
/// solver has moved away from the start: the guard must stop the solver before it sees it.
class PoisonedRosenbrock : public Rosenbrock {
 public:
  enum class Where { Value, Gradient } where;
  double poison;
  explicit PoisonedRosenbrock(Where w, double v) : where(w), poison(v) {}
  int evals = 0, grads = 0;
  std::vector<double> after;  ///< every value the solver received after the poisoned one
  bool poisoned = false;
  bool eval(const double* z, double& f, double* g) override {
    Rosenbrock::eval(z, f, g);
    ++evals;
    if (poisoned) after.push_back(f);
    if (where == Where::Value && evals == 3) {
      f = poison;
      poisoned = true;
    }
    return true;
  }
  bool gradient(const double* z, double* gr, double* jac) override {
    Rosenbrock::gradient(z, gr, jac);
    ++grads;
    if (where == Where::Gradient && grads == 2) {
      gr[1] = poison;
      poisoned = true;
    }
    return true;
  }
};

TEST(Solvers, ANanOrInfiniteValueOrGradientStopsTheSolverBeforeItSeesIt) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const char* algo : {"nlopt:LD_SLSQP", "nlopt:LD_LBFGS", "nlopt:LN_COBYLA", "ipopt"}) {
    for (auto where : {PoisonedRosenbrock::Where::Value, PoisonedRosenbrock::Where::Gradient}) {
      if (where == PoisonedRosenbrock::Where::Gradient && std::string(algo) == "nlopt:LN_COBYLA")
        continue;  // derivative-free: never asks a gradient
      for (double poison : {nan, kInf}) {
        SCOPED_TRACE(std::string(algo) +
                     (where == PoisonedRosenbrock::Where::Value ? " value " : " gradient ") +
                     std::to_string(poison));
        PoisonedRosenbrock p(where, poison);
        SolverOptions o;
        o.algorithm = algo;
        o.max_evals = 200;
        try {
          solve(p, {-1.2, 1.0}, o);
          FAIL() << "the solver went on past a non-finite "
                 << (where == PoisonedRosenbrock::Where::Value ? "value" : "gradient");
        } catch (const NonFiniteError& e) {
          EXPECT_NE(std::string(e.what()).find(where == PoisonedRosenbrock::Where::Value
                                                   ? "the objective or a constraint is not finite"
                                                   : "a derivative"),
                    std::string::npos)
              << e.what();
        }
        EXPECT_TRUE(p.poisoned);
        // Nothing more was evaluated once the solver was stopped (at most the cached point).
        EXPECT_LE(p.after.size(), 1u);
      }
    }
  }
}

}  // namespace
}  // namespace spm::optim
