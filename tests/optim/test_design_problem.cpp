// The design problem: exact gradients against central differences, formulations, starts.
#include <gtest/gtest.h>

#include <limits>
#include <utility>

#include "../test_util.hpp"
#include "fd_check.hpp"
#include "spm/gradient.hpp"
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
  // The gradients seed the key's field `index` through set_design_value, as set_design_key sets
  // it: key k is core field k, and the key's range is the field's in config units.
  ASSERT_EQ(design_keys().size(), design_fields().size());
  const std::pair<const char*, const char*> key_field[] = {
      {"alpha1_deg", "alpha1"},
      {"alpha2_deg", "alpha2"},
      {"beta_deg", "beta"},
      {"gamma_deg", "gamma"},
      {"radius_m", "radius"},
      {"proximal_density_kg_per_m", "rho1"},
      {"distal_density_kg_per_m", "rho2"},
      {"platform_density_kg_per_m3", "rhoP"},
      {"payload_mass_kg", "payload_mass"},
      {"actuator_inertia_kg_m2", "actuator_inertia"}};
  ASSERT_EQ(design_keys().size(), std::size(key_field));
  for (std::size_t n = 0; n < design_keys().size(); ++n) {
    const DesignKey& k = design_keys()[n];
    EXPECT_STREQ(k.key, key_field[n].first);
    ASSERT_EQ(k.index, static_cast<int>(n));
    const DesignField& f = design_fields()[static_cast<std::size_t>(k.index)];
    EXPECT_STREQ(f.name, key_field[n].second) << k.key;
    EXPECT_EQ(k.open_lo, f.range.open_lo) << k.key;
    EXPECT_EQ(k.open_hi, f.range.open_hi) << k.key;
    EXPECT_EQ(k.lo, f.range.lo / k.scale) << k.key;
    DesignParams p;
    set_design_key(p, k.key, 0.5);
    EXPECT_EQ(design_value(p, k.index), 0.5 * k.scale) << k.key;
    EXPECT_EQ(get_design_key(p, k.key), 0.5) << k.key;
    // The dual seed of a gradient goes to the same parameters.
    DesignParamsTpl<DesignDual> pd = DesignParams{}.cast<DesignDual>();
    set_design_value(pd, k.index, DesignDual::variable(0.5 * k.scale, 0));
    EXPECT_EQ(design_value(pd, k.index).v, 0.5 * k.scale) << k.key;
  }
  // The new keys: 0 allowed, and the actuator key sets the three joints alike.
  for (const char* key : {"payload_mass_kg", "actuator_inertia_kg_m2"}) {
    const DesignKey* k = find_design_key(key);
    ASSERT_NE(k, nullptr);
    EXPECT_EQ(k->lo, 0);
    EXPECT_FALSE(k->open_lo);
    EXPECT_EQ(k->hi, std::numeric_limits<double>::infinity());
    EXPECT_TRUE(k->range().contains(0));
  }
  EXPECT_STREQ(find_design_key("payload_mass_kg")->unit, "kg");
  EXPECT_STREQ(find_design_key("actuator_inertia_kg_m2")->unit, "kg m^2");
  DesignParams p;
  set_design_key(p, "actuator_inertia_kg_m2", 2e-3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(p.actuator_inertia[i], 2e-3);
  p.actuator_inertia[1] = 5e-3;
  EXPECT_EQ(get_design_key(p, "actuator_inertia_kg_m2"), 2e-3);
  set_design_key(p, "payload_mass_kg", 1.5);
  EXPECT_EQ(p.payload_mass, 1.5);
  DesignParamsTpl<DesignDual> pd = p.cast<DesignDual>();
  set_design_value(pd, find_design_key("actuator_inertia_kg_m2")->index,
                   DesignDual::variable(1e-3, 3));
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(pd.actuator_inertia[i].v, 1e-3);
    EXPECT_EQ(pd.actuator_inertia[i].d[3], 1);
  }
}

TEST(DesignProblem, ClosedLowerBoundsAdmitZero) {
  // payload_mass_kg and actuator_inertia_kg_m2 may start at 0 (ProblemSpec::validate); below 0
  // they leave the key's range, written with its closed end.
  ProblemSpec s = paper_spec();
  s.variables = {
      {"alpha1_deg", 60, 120}, {"payload_mass_kg", 0, 2}, {"actuator_inertia_kg_m2", 0, 1e-3}};
  EXPECT_TRUE(s.validate().empty());
  s.variables[1].lo = -1;
  const auto e = s.validate();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].field, "variables/payload_mass_kg");
  EXPECT_NE(e[0].message.find("leaves the key's range [0, inf) kg"), std::string::npos)
      << e[0].message;
  // An open lower end still excludes its end.
  s.variables = {{"radius_m", 0, 1}};
  ASSERT_EQ(s.validate().size(), 1u);
  EXPECT_NE(s.validate()[0].message.find("(0, inf)"), std::string::npos);
}

TEST(DesignProblem, PayloadAndActuatorGradientsMatchCentralDifferences) {
  // Exact gradients with respect to the payload mass and the (identical) actuator inertias,
  // with a payload off O (so its mass moves the torques through the weight and the inertia)
  // and a rotor inertia, against Richardson central differences (fd_check.hpp: 1e-6).
  ProblemSpec s = paper_spec();
  s.base.payload_mass = 0.4;
  s.base.payload_com = Eigen::Vector3d(0.01, -0.02, 0.08);
  s.base.payload_inertia << 4e-4, 1e-5, 0, 1e-5, 3e-4, -2e-5, 0, -2e-5, 2e-4;
  s.base.actuator_inertia = {2e-4, 2e-4, 2e-4};
  s.variables = {
      {"payload_mass_kg", 0, 2}, {"actuator_inertia_kg_m2", 0, 1e-3}, {"gamma_deg", 15, 60}};
  struct Case {
    const char* objective;
    std::vector<Bound> bounds;
  };
  const std::vector<Case> cases = {
      {"rms_torque_Nm", {{"moving_mass_kg", std::nullopt, 3.0}, {"energy_J", std::nullopt, 50.0}}},
      {"peak_torque_Nm", {{"gravity_rms_share", std::nullopt, 0.9999}}},
  };
  for (const Case& c : cases) {
    s.objective = c.objective;
    s.maximize = false;
    s.constraints = c.bounds;
    ASSERT_TRUE(s.validate().empty());
    Formulation form;
    ASSERT_FALSE(choose_formulation(s, *find_algorithm("ipopt"), form));
    const PointEval p0 = evaluate_point(s, s.start());
    ASSERT_TRUE(p0.design_feasible);
    DesignProblem p(s, form, std::abs(p0.objective));
    std::vector<double> x = s.start();
    x[0] += 0.3;
    x[1] += 1e-4;
    x[2] += 1.5;
    const PointEval px = evaluate_point(s, x);
    ASSERT_TRUE(px.design_feasible);
    expect_exact_gradients(p, p.z_of(x, px), c.objective);
    // The payload's and the rotors' directions are not zero: they do move the metric.
    std::vector<double> gf(p.n()), J(static_cast<std::size_t>(p.m()) * p.n());
    ASSERT_TRUE(p.gradient(p.z_of(x, px).data(), gf.data(), J.data()));
    if (form == Formulation::Direct) {
      EXPECT_NE(gf[0], 0);
      EXPECT_NE(gf[1], 0);
    }
  }
  // At 0 (the closed lower end): the gradient there is the one-sided derivative, still exact.
  s.objective = "rms_torque_Nm";
  s.constraints = {};
  s.base.payload_mass = 0;
  s.base.actuator_inertia = {0, 0, 0};
  Formulation form;
  ASSERT_FALSE(choose_formulation(s, *find_algorithm("ipopt"), form));
  const PointEval p0 = evaluate_point(s, s.start());
  ASSERT_TRUE(p0.design_feasible);
  DesignProblem p(s, form, std::abs(p0.objective));
  std::vector<double> gf(p.n()), J(static_cast<std::size_t>(p.m()) * p.n());
  const std::vector<double> z0 = p.z_of(s.start(), p0);
  ASSERT_TRUE(p.gradient(z0.data(), gf.data(), J.data()));
  // One-sided (forward) differences of the objective at z = 0, second order.
  for (int j = 0; j < 2; ++j) {
    auto f_at = [&](double h) {
      std::vector<double> z = z0, g(static_cast<std::size_t>(p.m()));
      z[static_cast<std::size_t>(j)] += h;
      double f = 0;
      EXPECT_TRUE(p.eval(z.data(), f, g.data()));
      return f;
    };
    const double h = 1e-5;
    const double fd = (-3 * f_at(0) + 4 * f_at(h) - f_at(2 * h)) / (2 * h);
    EXPECT_NEAR(gf[static_cast<std::size_t>(j)], fd, 1e-6 * std::max(1.0, std::abs(fd))) << j;
    EXPECT_NE(gf[static_cast<std::size_t>(j)], 0) << j;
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
