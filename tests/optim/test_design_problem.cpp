// The design problem: exact gradients against central differences, formulations, starts.
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "fd_check.hpp"
#include "spm/optim/design_space.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/optim/problem.hpp"
#include "spm/paper.hpp"

namespace spm::optim {
namespace {

ProblemSpec paper_spec() {
  ProblemSpec s;
  s.base = paper_design();
  s.base.radius = 0.15;
  s.base.rho1 = s.base.rho2 = 0.432;
  s.base.rhoP = 2700;
  s.samples = std::make_shared<const std::vector<PoseSample>>(
      sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.05}));
  s.variables = {{"alpha1_deg", 60, 120},
                 {"alpha2_deg", 60, 120},
                 {"beta_deg", 20, 70},
                 {"gamma_deg", 15, 60},
                 {"proximal_density_kg_per_m", 0.2, 1.0}};
  return s;
}

TEST(DesignProblem, ExactGradientsMatchCentralDifferences) {
  ProblemSpec s = paper_spec();
  s.orientations = std::make_shared<const std::vector<Eigen::Matrix3d>>(
      workspace_orientations(WorkspaceRegion{0.4, -0.3, 0.3, 200}));
  struct Case {
    const char* objective;
    bool maximize;
    std::vector<Bound> bounds;
  };
  const std::vector<Case> cases = {
      {"rms_torque_Nm",
       false,
       {{"mean_inverse_cond", 0.4, std::nullopt}, {"moving_mass_kg", std::nullopt, 3.0}}},
      {"peak_torque_Nm",
       false,
       {{"max_cond", std::nullopt, 8.0}, {"serial_margin", 0.1, std::nullopt}}},
      {"serial_margin",
       true,
       {{"gravity_rms_share", std::nullopt, 0.9999}, {"energy_J", std::nullopt, 50.0}}},
      {"gci", true, {{"parallel_margin", 0.05, std::nullopt}, {"min_cond", 1.01, std::nullopt}}},
  };
  for (const Case& c : cases) {
    s.objective = c.objective;
    s.maximize = c.maximize;
    s.constraints = c.bounds;
    ASSERT_TRUE(s.validate().empty());
    Formulation form;
    ASSERT_FALSE(choose_formulation(s, *find_algorithm("ipopt"), form));
    ASSERT_EQ(form, Formulation::Epigraph);
    const PointEval p0 = evaluate_point(s, s.start());
    ASSERT_TRUE(p0.design_feasible);
    DesignProblem p(s, form, std::abs(p0.objective));
    // An interior point away from the start (so every variable is exercised).
    std::vector<double> x = s.start();
    x[0] += 3.1;
    x[1] -= 2.3;
    x[2] += 1.7;
    x[3] += 2.2;
    x[4] += 0.05;
    const PointEval px = evaluate_point(s, x);
    ASSERT_TRUE(px.design_feasible);
    const std::vector<double> z = p.z_of(x, px);
    expect_exact_gradients(p, z, c.objective);
  }
}

TEST(DesignProblem, ScalarizedSubproblemGradientsMatchCentralDifferences) {
  // An NNC-like subproblem: minimize normalized (1 - mean_inverse_cond) subject to a line in the
  // normalized (peak torque, 1 - mean 1/kappa) plane, the peak torque in epigraph form; plus a
  // margin entering with the sign of a maximum-of-minimum (its own epigraph variable).
  ProblemSpec s = paper_spec();
  s.lin_metrics = {"peak_torque_Nm", "mean_inverse_cond", "serial_margin"};
  s.lin_objective = LinearForm{{0.0, -2.0, -0.1}, 1.5};
  s.lin_constraints = {LinearForm{{1.0 / 0.5, 2.0, 0.0}, -2.0}};
  Formulation form;
  ASSERT_FALSE(choose_formulation(s, *find_algorithm("ipopt"), form));
  const PointEval p0 = evaluate_point(s, s.start());
  ASSERT_TRUE(p0.design_feasible);
  EXPECT_NEAR(p0.objective,
              1.5 - 2.0 * p0.metrics.mean_inverse_cond - 0.1 * p0.metrics.serial_margin, 1e-15);
  ASSERT_EQ(p0.linear.size(), 1u);
  DesignProblem p(s, form, 1.0, {p0.metrics.peak_torque_Nm, 1.0, p0.metrics.serial_margin});
  EXPECT_EQ(p.n(), 5 + 2);  // two epigraph variables: peak torque and serial margin
  std::vector<double> x = s.start();
  x[0] += 2.0;
  x[2] -= 3.0;
  const PointEval px = evaluate_point(s, x);
  ASSERT_TRUE(px.design_feasible);
  const std::vector<double> z = p.z_of(x, px);
  expect_exact_gradients(p, z, "scalarized");
  // A maximum weighed with the wrong sign has no epigraph form.
  s.lin_objective = LinearForm{{-1.0, 0.0, 0.0}, 0.0};
  EXPECT_TRUE(choose_formulation(s, *find_algorithm("ipopt"), form).has_value());
  EXPECT_FALSE(choose_formulation(s, *find_algorithm("nlopt:LN_COBYLA"), form).has_value());
}

TEST(DesignProblem, GradientAlgorithmsRefuseNonSmoothForms) {
  ProblemSpec s = paper_spec();
  Formulation f;
  s.objective = "peak_torque_Nm";
  s.maximize = true;
  EXPECT_TRUE(choose_formulation(s, *find_algorithm("ipopt"), f).has_value());
  EXPECT_FALSE(choose_formulation(s, *find_algorithm("nlopt:LN_COBYLA"), f).has_value());
  EXPECT_EQ(f, Formulation::Direct);
  s.maximize = false;
  s.constraints = {{"serial_margin", std::nullopt, 0.5}};
  EXPECT_TRUE(choose_formulation(s, *find_algorithm("nlopt:LD_SLSQP"), f).has_value());
}

TEST(DesignProblem, ValidationNamesEveryProblem) {
  ProblemSpec s = paper_spec();
  s.variables = {{"alpha1_deg", 100, 120},
                 {"alpha1_deg", 60, 120},
                 {"alpha3_deg", 1, 2},
                 {"beta_deg", 50, 40},
                 {"gamma_deg", 10, 95}};
  s.objective = "torque";
  s.constraints = {{"max_cond", 9.0, 8.0},
                   {"gci", 0.1, std::nullopt},
                   {"rms_torque_Nm", std::nullopt, std::nullopt}};
  s.constraint_tol = 2;
  const auto e = s.validate();
  const std::string all = [&] {
    std::string a;
    for (const auto& m : e) a += m.str() + "\n";
    return a;
  }();
  for (const char* what :
       {"alpha1_deg: the start 90", "alpha1_deg: appears twice", "alpha3_deg: not a numeric",
        "beta_deg: [50, 40] is inverted", "gamma_deg: [10, 95] leaves the key's range (0, 90)",
        "unknown metric \"torque\"", "min 9 is above max 8", "gci needs orientations",
        "needs \"min\", \"max\"", "constraint_tol: 2 is out of range"})
    EXPECT_NE(all.find(what), std::string::npos) << what << "\n" << all;
}

TEST(DesignProblem, EachKeysDirectionIsItsCoreFieldsIndex) {
  // The gradients seed direction `index` through design_member: it must be this key's member.
  ASSERT_EQ(design_keys().size(), design_fields().size());
  for (const DesignKey& k : design_keys()) {
    ASSERT_GE(k.index, 0);
    ASSERT_LT(k.index, static_cast<int>(design_fields().size()));
    EXPECT_EQ(design_fields()[static_cast<std::size_t>(k.index)].member, k.member) << k.key;
    DesignParams p;
    design_member(p, k.index) = 0.5;
    EXPECT_EQ(p.*k.member, 0.5) << k.key;
  }
}

TEST(DesignProblem, StartPointsAreReproducibleInsideTheBounds) {
  const ProblemSpec s = paper_spec();
  const auto a = start_points(s, 16, 1), b = start_points(s, 16, 1), c = start_points(s, 16, 2);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_EQ(a[0], s.start());
  for (const auto& x : a)
    for (std::size_t j = 0; j < x.size(); ++j) {
      EXPECT_GE(x[j], s.variables[j].lo);
      EXPECT_LE(x[j], s.variables[j].hi);
    }
  EXPECT_NE(derive_seed(1, 0), derive_seed(1, 1));
  EXPECT_EQ(derive_seed(5, 3), derive_seed(5, 3));
}

}  // namespace
}  // namespace spm::optim
