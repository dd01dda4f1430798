// The exchange over per-sample rows (optim/src/exchange.hpp) and the Jacobian structure given to
// Ipopt: the exchange's answer is the full-row solve's, meets every sample's row, and the
// structure covers every nonzero of a finite-difference Jacobian.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "fd_check.hpp"
#include "paper_problem.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/optim/problem.hpp"
#include "spm/paper.hpp"

namespace spm::optim {
namespace {

/// min t s.t. (x - c_k)^2 <= t, c_k = k / (N - 1): one family over k. From x = 0 the only
/// local maximum is c = 1, whose solve (x = 1, t = 0) violates c = 0 most: a second round with
/// both ends gives x = 0.5, t = 0.25.
class Chebyshev final : public NlpProblem {
 public:
  static constexpr int kN = 41;
  int n() const override { return 2; }
  int m() const override { return kN; }
  void bounds(double* lo, double* hi) const override {
    lo[0] = -1, hi[0] = 2, lo[1] = 0, hi[1] = 10;
  }
  void constraint_bounds(double* lo, double* hi) const override {
    for (int r = 0; r < kN; ++r) lo[r] = -std::numeric_limits<double>::infinity(), hi[r] = 0;
  }
  bool eval(const double* z, double& f, double* g) override {
    f = z[1];
    for (int r = 0; r < kN; ++r) g[r] = std::pow(z[0] - c(r), 2) - z[1];
    return true;
  }
  bool gradient(const double* z, double* gf, double* J) override {
    gf[0] = 0, gf[1] = 1;
    for (int r = 0; r < kN; ++r) J[2 * r] = 2 * (z[0] - c(r)), J[2 * r + 1] = -1;
    return true;
  }
  int row_family(int r, std::size_t& index) const override {
    index = static_cast<std::size_t>(r);
    return 0;
  }
  static double c(int r) { return static_cast<double>(r) / (kN - 1); }
};

TEST(Exchange, AddsTheRowsItsAnswerViolatesUntilEveryRowIsMet) {
  for (const char* algo : {"ipopt", "nlopt:LD_MMA"}) {
    SCOPED_TRACE(algo);
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 2000;
    o.ipopt.tol = 1e-10;
    o.nlopt.xtol_rel = 1e-10;
    Chebyshev p;
    const SolveResult r = solve(p, {0.0, 1.5}, o);
    EXPECT_TRUE(r.success) << r.status;
    SCOPED_TRACE(r.status + " x " + std::to_string(r.z[0]) + " t " + std::to_string(r.z[1]));
    EXPECT_EQ(r.rounds, 2);  // c = 1 alone, then c = 0 added
    EXPECT_EQ(r.rows_kept, 2);
    EXPECT_EQ(r.rows_total, Chebyshev::kN);
    // The solvers stop at their tolerances (1e-10) on a well-conditioned problem.
    EXPECT_NEAR(r.z[0], 0.5, 1e-6);
    EXPECT_NEAR(r.z[1], 0.25, 1e-6);
    o.exchange = false;
    const SolveResult full = solve(p, {0.0, 1.5}, o);
    EXPECT_EQ(full.rounds, 1);
    EXPECT_EQ(full.rows_kept, Chebyshev::kN);
    EXPECT_NEAR(full.z[0], r.z[0], 1e-6);
    EXPECT_NEAR(full.z[1], r.z[1], 1e-6);
  }
}

/// Chebyshev behind a first row that depends on no variable (g_0 = 0 in [-1, 1], as a
/// scalarization row whose coefficients are all 0): Ipopt's structure must still give every
/// later row its own index. Before the fix the rows after it were reported one row too high,
/// so Ipopt saw the constraints' derivatives on the wrong rows.
class ChebyshevBehindAnEmptyRow final : public NlpProblem {
 public:
  int n() const override { return 2; }
  int m() const override { return Chebyshev::kN + 1; }
  void bounds(double* lo, double* hi) const override { inner_.bounds(lo, hi); }
  void constraint_bounds(double* lo, double* hi) const override {
    lo[0] = -1, hi[0] = 1;
    inner_.constraint_bounds(lo + 1, hi + 1);
  }
  bool eval(const double* z, double& f, double* g) override {
    g[0] = 0;
    return inner_.eval(z, f, g + 1);
  }
  bool gradient(const double* z, double* gf, double* J) override {
    J[0] = J[1] = 0;
    return inner_.gradient(z, gf, J + 2);
  }
  bool depends(int r, int /*j*/) const override { return r != 0; }
  int row_family(int r, std::size_t& index) const override {
    if (r == 0) return -1;
    index = static_cast<std::size_t>(r - 1);
    return 0;
  }

 private:
  mutable Chebyshev inner_;
};

TEST(Exchange, IpoptKeepsEachRowsIndexBehindARowWithoutNonzeros) {
  for (bool exchange : {true, false}) {
    SCOPED_TRACE(exchange);
    SolverOptions o;
    o.algorithm = "ipopt";
    o.max_evals = 2000;
    o.ipopt.tol = 1e-10;
    o.exchange = exchange;
    ChebyshevBehindAnEmptyRow p;
    const SolveResult r = solve(p, {0.0, 1.5}, o);
    EXPECT_TRUE(r.success) << r.status;
    EXPECT_TRUE(r.rows_verified);
    // As Chebyshev alone (tolerances as there).
    EXPECT_NEAR(r.z[0], 0.5, 1e-6);
    EXPECT_NEAR(r.z[1], 0.25, 1e-6);
  }
}

TEST(Exchange, AnAnswerEndedByTheCapIsCheckedOnEveryRow) {
  // Capped after its first round (whose answer x = 1 violates the row c = 0 it left out): the
  // answer is returned as it is, and marked unverified.
  SolverOptions o;
  o.algorithm = "ipopt";
  o.ipopt.tol = 1e-10;
  Chebyshev p;
  o.max_evals = 2000;
  const int first_round = solve(p, {0.0, 1.5}, o).evals;  // the whole exchange, to size the cap
  ASSERT_GT(first_round, 10);
  bool unverified = false;
  for (int cap = 5; cap < first_round; cap += 3) {
    o.max_evals = cap;
    const SolveResult r = solve(p, {0.0, 1.5}, o);
    if (r.rounds != 1) continue;  // capped in a later round
    // x far from 0.5 leaves the row c = 0 or c = 1 violated unless t covers it.
    double worst = -1e300;
    for (int k = 0; k < Chebyshev::kN; ++k)
      worst = std::max(worst, std::pow(r.z[0] - Chebyshev::c(k), 2) - r.z[1]);
    if (worst > 1e-6) {
      EXPECT_FALSE(r.rows_verified) << cap;
      unverified = true;
    } else {
      EXPECT_TRUE(r.rows_verified) << cap;
    }
  }
  EXPECT_TRUE(unverified);
}

/// phi = 0.3 sin(1.5 t) on [0, 2] s: through the home pose phi = 0 at t = 0
/// (tests/optim/test_home_pose.cpp's trajectory).
HarmonicTrajectory through_home() {
  std::array<HarmonicAngle, 3> a;
  a[1].terms = {{HarmonicTerm::Fn::Sin, 0.3, 1.5, 0.0}};
  return HarmonicTrajectory(a);
}

struct Case {
  const char* name;
  ProblemSpec spec;
};

std::vector<Case> cases() {
  std::vector<Case> v;
  ProblemSpec s = test::paper_problem();  // the default study's first objective
  s.objective = "peak_torque_Nm";
  s.constraints = {{"serial_margin", 0.1, std::nullopt}};
  v.push_back({"paper", s});
  ProblemSpec h;  // a light, aluminium-like mechanism through the home pose
  h.base = paper_design();
  h.base.radius = 0.1;
  h.base.rho1 = h.base.rho2 = 0.432;
  h.base.rhoP = 2700;
  h.samples =
      std::make_shared<const std::vector<PoseSample>>(sample(through_home(), TimeGrid{0, 2, 0.02}));
  h.variables = {{"alpha1_deg", 45, 120},
                 {"alpha2_deg", 45, 120},
                 {"beta_deg", 15, 80},
                 {"gamma_deg", 15, 80},
                 {"proximal_density_kg_per_m", 0.2, 1.0}};
  h.objective = "peak_torque_Nm";
  h.constraints = {{"max_cond", std::nullopt, 8.0}, {"serial_margin", 0.1, std::nullopt}};
  v.push_back({"through home", h});
  return v;
}

TEST(Exchange, IpoptAnswerIsTheFullRowSolvesAndMeetsEverySamplesRow) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const ProblemSpec& s = c.spec;
    ASSERT_TRUE(s.validate().empty());
    const PointEval p0 = evaluate_point(s, s.start());
    ASSERT_TRUE(p0.feasible);
    const double scale = std::abs(p0.objective);
    struct Run {
      SolveResult r;
      PointEval at;
    };
    // Ipopt from z (the start's z when empty), with or without the exchange.
    auto run = [&](bool exchange, std::vector<double> z) {
      SolverOptions o;
      o.algorithm = "ipopt";
      o.max_evals = 1000;
      o.exchange = exchange;
      DesignProblem p(s, Formulation::Epigraph, scale);
      if (z.empty()) p.evaluate_start(s.start(), z);
      Run out{solve(p, z, o), {}};
      const SolveResult& r = out.r;
      EXPECT_EQ(r.status, "Solve_Succeeded");
      EXPECT_EQ(r.rows_total, p.m());
      if (exchange) {
        EXPECT_GE(r.rounds, 1);
        EXPECT_LT(r.rows_kept, r.rows_total / 4);  // most rows never given to Ipopt
      } else {
        EXPECT_EQ(r.rounds, 1);
        EXPECT_EQ(r.rows_kept, r.rows_total);
      }
      out.at = evaluate_point(s, p.x_of(r.z.data()));
      // (b) The answer checked on every row of the problem, not only on the rows kept: none is
      // violated beyond Ipopt's own feasibility on the rows it had (about 1e-8 here).
      std::vector<double> g(static_cast<std::size_t>(p.m()));
      double f = 0;
      EXPECT_TRUE(p.eval(r.z.data(), f, g.data()));
      double worst = -1;
      for (double v : g) worst = std::max(worst, v);
      EXPECT_LE(worst, 1e-7) << "a sample's row is violated";
      EXPECT_TRUE(out.at.feasible) << out.at.violation;
      // t stands for the peak over every sample ((tau/s)^2 <= t^2 + 1e-7 at t ~ 0.15).
      EXPECT_LE(out.at.objective / scale, r.z.back() * (1 + 1e-5));
      return out;
    };
    const Run ex = run(true, {}), full = run(false, {});
    // (a) The peak torque is not convex: from the same start the two solves may take different
    // paths to different local minima. So the exchange's answer is checked as a minimum of the
    // full problem: a full-row solve started there stays there. Ipopt stops at tol 1e-8 on the
    // scaled NLP, so the peaks agree to 1e-6 relative, the designs to 1e-3 of their range.
    const Run full_from_ex = run(false, ex.r.z), ex_from_full = run(true, full.r.z);
    EXPECT_NEAR(full_from_ex.at.objective, ex.at.objective, 1e-6 * ex.at.objective);
    for (std::size_t j = 0; j < ex.at.x.size(); ++j)
      EXPECT_NEAR(full_from_ex.at.x[j], ex.at.x[j], 1e-3 * (s.variables[j].hi - s.variables[j].lo))
          << s.variables[j].key;
    // And the exchange from the full-row answer is never worse than it (on the paper case it
    // leaves it for a lower minimum: 2.879 against 3.159 N m).
    EXPECT_LE(ex_from_full.at.objective, full.at.objective * (1 + 1e-6));
    if (std::string(c.name) == "through home") {  // here both find the same minimum
      EXPECT_NEAR(ex.at.objective, full.at.objective, 1e-6 * full.at.objective);
      for (std::size_t j = 0; j < ex.at.x.size(); ++j)
        EXPECT_NEAR(ex.at.x[j], full.at.x[j], 1e-3 * (s.variables[j].hi - s.variables[j].lo));
    }
    EXPECT_LT(ex.at.objective, 0.9 * p0.objective);  // a real improvement on the start
  }
}

TEST(Exchange, StructureCoversEveryNonzeroOfAFiniteDifferenceJacobian) {
  // Epigraph rows of the objective (t), bound rows (no t), and an NNC-like scalarization with
  // two epigraph variables of its own.
  ProblemSpec s = cases()[1].spec;
  ProblemSpec lin = s;
  lin.lin_metrics = {"peak_torque_Nm", "mean_inverse_cond", "serial_margin"};
  lin.lin_objective = LinearForm{{0.0, -2.0, -0.1}, 1.5};
  lin.lin_constraints = {LinearForm{{1.0 / 0.5, 2.0, 0.0}, -2.0}, LinearForm{{0.0, 0.0, -1.0}, 0}};
  for (const ProblemSpec* spec : {&s, &lin}) {
    SCOPED_TRACE(spec == &s ? "epigraph" : "scalarized");
    const PointEval p0 = evaluate_point(*spec, spec->start());
    ASSERT_TRUE(p0.design_feasible);
    DesignProblem p(*spec, Formulation::Epigraph, std::abs(p0.objective),
                    {p0.metrics.peak_torque_Nm, 1.0, p0.metrics.serial_margin});
    std::vector<double> x = spec->start();
    x[0] += 2.0;
    x[2] -= 3.0;
    const PointEval px = evaluate_point(*spec, x);
    const std::vector<double> z = p.z_of(x, px);
    std::vector<double> gf, J;
    fd_gradient(p, z, gf, J);
    const int n = p.n();
    int structural = 0, zeros = 0;
    for (int r = 0; r < p.m(); ++r)
      for (int j = 0; j < n; ++j) {
        const double d = J[static_cast<std::size_t>(r) * n + j];
        if (p.depends(r, j)) {
          ++structural;
        } else {
          ++zeros;
          EXPECT_EQ(d, 0.0) << "row " << r << " column " << j;  // exactly: z_j never enters
        }
      }
    EXPECT_GT(zeros, 0);
    // Every structural entry of an epigraph variable is a real dependence (-2 t, -1 or +1).
    const int nv = static_cast<int>(spec->variables.size());
    for (int r = 0; r < p.m(); ++r)
      for (int j = nv; j < n; ++j)
        if (p.depends(r, j)) {
          EXPECT_NE(J[static_cast<std::size_t>(r) * n + j], 0.0) << r << " " << j;
        }
    EXPECT_LT(structural, p.m() * n);
  }
}

}  // namespace
}  // namespace spm::optim
