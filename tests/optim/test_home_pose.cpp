// Trajectories through and resting at the upright home pose (phi = 0, where the ZXZ Euler
// angles are singular but the mechanism is not, and where a symmetric mechanism's J J^T has a
// repeated eigenvalue): exact, finite gradients of every metric, and every gradient-based
// solver and a Pareto method improving on their start there without a single fault.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "../test_util.hpp"
#include "fd_check.hpp"
#include "spm/optim/design_pareto.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/optim/pareto.hpp"
#include "spm/optim/pareto_methods.hpp"
#include "spm/optim/problem.hpp"
#include "spm/paper.hpp"
#include "spm/workspace.hpp"

namespace spm::optim {
namespace {

/// At rest at the home pose until t0, then tilting and turning: phi = a (t - t0)^3,
/// psi = b (t - t0)^3 (C2 at t0, so the rates and accelerations are continuous).
class RestThenTilt final : public Trajectory {
 public:
  void evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xd,
                Eigen::Vector3d& xdd) const override {
    x.setZero();
    xd.setZero();
    xdd.setZero();
    if (t <= t0_) return;
    const double s = t - t0_;
    for (int k : {0, 1}) {
      const double c = k == 0 ? b_ : a_;
      x[k] = c * s * s * s;
      xd[k] = 3 * c * s * s;
      xdd[k] = 6 * c * s;
    }
  }
  double t_min() const override { return 0; }
  double t_max() const override { return 2; }

 private:
  double t0_ = 0.6, a_ = 0.12, b_ = 0.2;
};

/// phi = 0.3 sin(1.5 t) on [0, 2] s, psi = delta = 0: the trajectory, at phi = 0 at t = 0.
HarmonicTrajectory through_home() {
  std::array<HarmonicAngle, 3> a;
  a[1].terms = {{HarmonicTerm::Fn::Sin, 0.3, 1.5, 0.0}};
  return HarmonicTrajectory(a);
}

ProblemSpec home_spec(const Trajectory& traj) {
  ProblemSpec s;
  s.base = paper_design();
  s.base.radius = 0.1;
  s.base.rho1 = s.base.rho2 = 0.432;
  s.base.rhoP = 2700;
  s.samples = std::make_shared<const std::vector<PoseSample>>(sample(traj, TimeGrid{0, 2, 0.02}));
  s.variables = {{"alpha1_deg", 45, 120},
                 {"alpha2_deg", 45, 120},
                 {"beta_deg", 15, 80},
                 {"gamma_deg", 15, 80},
                 {"proximal_density_kg_per_m", 0.2, 1.0}};
  return s;
}

std::size_t home_samples(const ProblemSpec& s) {
  std::size_t n = 0;
  for (const PoseSample& p : *s.samples) n += p.sin_phi == 0 ? 1 : 0;
  return n;
}

TEST(HomePose, TheTestTrajectoriesVisitAndRestAtTheHomePose) {
  EXPECT_EQ(home_samples(home_spec(through_home())), 1u);  // t = 0
  const ProblemSpec rest = home_spec(RestThenTilt{});
  EXPECT_EQ(home_samples(rest), 31u);  // t = 0 .. 0.6 s
  EXPECT_TRUE((*rest.samples)[10].omega.isZero(0));
  EXPECT_TRUE((*rest.samples)[10].Rp.isIdentity(0));
}

TEST(HomePose, GradientsOfEveryMetricAreFiniteAndMatchCentralDifferences) {
  struct Case {
    const char* objective;
    bool maximize;
    std::vector<Bound> bounds;
  };
  // Together: every metric with a gradient, smooth ones as objectives and Metric rows, max and
  // min ones in their epigraph rows (one per sample: the home samples included).
  const std::vector<Case> cases = {
      {"rms_torque_Nm",
       false,
       {{"mean_inverse_cond", 0.2, std::nullopt}, {"moving_mass_kg", std::nullopt, 3.0}}},
      {"peak_torque_Nm",
       false,
       {{"max_cond", std::nullopt, 20.0}, {"serial_margin", 0.05, std::nullopt}}},
      {"mean_inverse_cond",
       true,
       {{"gravity_rms_share", std::nullopt, 0.9999}, {"energy_J", std::nullopt, 50.0}}},
      {"serial_margin",
       true,
       {{"rms_tau_acc_Nm", std::nullopt, 10.0}, {"rms_tau_vel_Nm", std::nullopt, 10.0}}},
      {"gci",
       true,
       {{"parallel_margin", 0.01, std::nullopt},
        {"min_cond", 1.001, std::nullopt},
        {"rms_tau_grav_Nm", std::nullopt, 10.0}}},
  };
  const RestThenTilt rest;
  const HarmonicTrajectory through = through_home();
  for (const Trajectory* traj :
       {static_cast<const Trajectory*>(&through), static_cast<const Trajectory*>(&rest)}) {
    ProblemSpec s = home_spec(*traj);
    // The workspace holds the home pose itself besides quasi-random tilts.
    auto ori = workspace_orientations(WorkspaceRegion{0.5, -0.3, 0.3, 100});
    ori.push_back(Eigen::Matrix3d::Identity());
    s.orientations = std::make_shared<const std::vector<Eigen::Matrix3d>>(ori);
    for (const Case& c : cases) {
      const std::string label =
          std::string(traj == &rest ? "resting: " : "through: ") + c.objective;
      SCOPED_TRACE(label);
      s.objective = c.objective;
      s.maximize = c.maximize;
      s.constraints = c.bounds;
      ASSERT_TRUE(s.validate().empty());
      Formulation form;
      ASSERT_FALSE(choose_formulation(s, *find_algorithm("ipopt"), form));
      // The start (the paper's angles: J J^T has a double eigenvalue at the home pose) and an
      // interior point away from it.
      std::vector<double> x1 = s.start();
      x1[0] -= 12.0;
      x1[1] += 7.5;
      x1[2] += 4.0;
      x1[3] += 9.0;
      x1[4] -= 0.1;
      for (const std::vector<double>& x : {s.start(), x1}) {
        const PointEval px = evaluate_point(s, x);
        ASSERT_TRUE(px.design_feasible) << px.infeasibility.message();
        ASSERT_TRUE(px.fault.empty()) << px.fault;
        DesignProblem p(s, form, std::abs(px.objective));
        const std::vector<double> z = p.z_of(x, px);
        expect_exact_gradients(p, z, label);
      }
    }
  }
}

TEST(HomePose, EveryGradientSolverImprovesOnItsStartWithoutAFault) {
  const RestThenTilt rest;
  const HarmonicTrajectory through = through_home();
  for (const Trajectory* traj :
       {static_cast<const Trajectory*>(&through), static_cast<const Trajectory*>(&rest)}) {
    ProblemSpec s = home_spec(*traj);
    // The failing case of the issue: the torque with a bound on the condition number (one
    // epigraph row per sample, the home samples among them), and the dexterity itself.
    for (int objective = 0; objective < 2; ++objective) {
      s.objective = objective == 0 ? "rms_torque_Nm" : "mean_inverse_cond";
      s.maximize = objective == 1;
      s.constraints = {{"max_cond", std::nullopt, 8.0}, {"serial_margin", 0.1, std::nullopt}};
      for (const AlgorithmInfo& a : algorithms()) {
        if (!a.gradient) continue;
        SCOPED_TRACE(std::string(traj == &rest ? "resting, " : "through, ") + s.objective + ", " +
                     a.name);
        SolverOptions o;
        o.algorithm = a.name;
        o.max_evals = 60;
        MultiStartOptions ms;
        ms.starts = 1;
        ms.threads = 2;
        const OptimizeResult r = optimize(s, o, ms);
        ASSERT_EQ(r.starts.size(), 1u);
        const StartResult& st = r.starts[0];
        EXPECT_FALSE(st.failed) << st.error << " " << st.solve.status;
        EXPECT_LE(st.history.size(), 60u);  // the hard cap
        for (const PointEval& p : st.history) {
          EXPECT_TRUE(p.fault.empty()) << p.fault;
          for (double v : p.x) EXPECT_TRUE(std::isfinite(v));
        }
        ASSERT_TRUE(r.found);
        ASSERT_TRUE(r.reference.feasible);
        // Better than the start by more than rounding: these starts are far from optimal.
        if (s.maximize)
          EXPECT_GT(r.best.objective, r.reference.objective * 1.01);
        else
          EXPECT_LT(r.best.objective, r.reference.objective * 0.99);
      }
    }
  }
}

TEST(HomePose, AParetoMethodOnATrajectoryRestingAtHomeDominatesItsStart) {
  ProblemSpec s = home_spec(RestThenTilt{});
  s.constraints = {{"serial_margin", 0.1, std::nullopt}};
  SolverOptions o;
  o.algorithm = "nlopt:LD_SLSQP";
  o.max_evals = 30;
  DesignMultiObjective problem(s, {{"peak_torque_Nm", false}, {"mean_inverse_cond", true}}, o, 2);
  ParetoOptions po;
  po.method = "nnc";
  po.points = 7;
  po.threads = 2;
  const ParetoRun run = run_pareto(problem, po);
  std::size_t faults = 0, failed = 0, solved = 0;
  std::vector<ObjectiveVector> f;
  for (const Candidate& c : run.candidates) {
    faults += c.fault ? 1 : 0;
    failed += c.from_failed ? 1 : 0;
    f.push_back(c.feasible ? c.f : ObjectiveVector(2, NAN));
  }
  for (long k : run.solutions) solved += k >= 0 ? 1 : 0;
  EXPECT_EQ(faults, 0u);
  EXPECT_EQ(failed, 0u);
  EXPECT_EQ(solved, run.solutions.size());
  const ObjectiveVector start = problem.objective_vector(evaluate_point(s, s.start()));
  std::size_t dominating = 0;
  for (std::size_t i : non_dominated(f)) dominating += dominates(f[i], start) ? 1 : 0;
  EXPECT_GE(dominating, 3u);
}

}  // namespace
}  // namespace spm::optim
