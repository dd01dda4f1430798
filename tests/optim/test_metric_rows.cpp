// Every optimizable metric of the metric table, as an objective and as a bound, in the form a
// gradient solver gets: its exact derivatives against central differences. A metric added to
// the table is checked here without a line of this file changing. And the metric the table
// gained last, the peak joint speed, bounding a real optimization.
#include <gtest/gtest.h>

#include "fd_check.hpp"
#include "spm/metric_table.hpp"
#include "spm/optim/design_space.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/optim/problem.hpp"
#include "spm/paper.hpp"

namespace spm::optim {
namespace {

/// Not the paper's design: other arcs and cones, heavier links.
ProblemSpec other_spec() {
  ProblemSpec s;
  s.base = paper_design();
  set_design_key(s.base, "alpha1_deg", 75);
  set_design_key(s.base, "alpha2_deg", 95);
  set_design_key(s.base, "beta_deg", 40);
  set_design_key(s.base, "gamma_deg", 30);
  s.base.radius = 0.12;
  s.base.rho1 = s.base.rho2 = 0.6;
  s.samples = std::make_shared<const std::vector<PoseSample>>(
      sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.1}));
  s.orientations = std::make_shared<const std::vector<Eigen::Matrix3d>>(
      workspace_orientations(WorkspaceRegion{0.4, -0.3, 0.3, 100}));
  s.variables = {{"alpha1_deg", 60, 120},
                 {"alpha2_deg", 60, 120},
                 {"beta_deg", 20, 70},
                 {"gamma_deg", 15, 60},
                 {"distal_density_kg_per_m", 0.2, 1.0}};
  return s;
}

/// An interior point away from the start, so that every variable is exercised.
std::vector<double> moved(const ProblemSpec& s) {
  std::vector<double> x = s.start();
  x[0] += 2.1;
  x[1] -= 1.7;
  x[2] += 1.3;
  x[3] += 1.9;
  x[4] += 0.04;
  return x;
}

TEST(MetricRows, EveryOptimizableMetricHasExactDerivativesAsObjectiveAndAsBound) {
  ASSERT_GE(optimizable_metrics().size(), 16u);
  for (const MetricDef* d : optimizable_metrics()) {
    const std::string name(d->name);
    for (const bool as_objective : {true, false}) {
      ProblemSpec s = other_spec();
      const PointEval at = evaluate_point(s, moved(s));
      ASSERT_TRUE(at.design_feasible) << at.infeasibility.message();
      const double v = metric_value(*d, at.metrics, at.workspace ? &*at.workspace : nullptr);
      ASSERT_TRUE(std::isfinite(v)) << name;
      // The side that has an epigraph form: a maximum from above, a minimum from below.
      const bool from_below = d->kind == MetricKind::Min;
      if (as_objective) {
        s.objective = name;
        s.maximize = from_below;
      } else {
        s.objective = "rms_torque_Nm";
        s.constraints = {from_below ? Bound{name, 1.2 * v, std::nullopt}
                                    : Bound{name, std::nullopt, 0.8 * v}};
      }
      ASSERT_TRUE(s.validate().empty()) << name;
      Formulation form;
      ASSERT_FALSE(choose_formulation(s, *find_algorithm("nlopt:LD_SLSQP"), form)) << name;
      ASSERT_EQ(form, Formulation::Epigraph);
      const PointEval p0 = evaluate_point(s, s.start());
      ASSERT_TRUE(p0.design_feasible);
      DesignProblem p(s, form, std::abs(p0.objective));
      // Max and Min metrics become one row per sample (and joint or leg); a smooth objective
      // is no row, a smooth bound one.
      const std::size_t rows =
          d->kind != MetricKind::Sum
              ? s.samples->size() * static_cast<std::size_t>(per_sample(d->sample))
              : (as_objective ? 0 : 1);
      EXPECT_EQ(static_cast<std::size_t>(p.m()), rows) << name;
      expect_exact_gradients(p, p.z_of(moved(s), evaluate_point(s, moved(s))),
                             name + (as_objective ? " (objective)" : " (bound)"));
    }
  }
}

TEST(MetricRows, ABoundOnThePeakJointSpeedHoldsAtTheOptimumOfEitherFormulation) {
  // Minimize the RMS torque with the joints no faster than 97% of the start design's peak:
  // SLSQP gets one row per sample and joint, COBYLA the metric itself.
  ProblemSpec s = other_spec();
  s.orientations = nullptr;
  s.variables.resize(4);  // the geometry only
  const PointEval start = evaluate_point(s, s.start());
  ASSERT_TRUE(start.design_feasible);
  const double cap = 0.97 * start.metrics.peak_thetadot_rad_per_s;
  s.constraints = {{"peak_thetadot_rad_per_s", std::nullopt, cap},
                   {"serial_margin", 0.1, std::nullopt}};
  for (const char* algo : {"nlopt:LD_SLSQP", "nlopt:LN_COBYLA"}) {
    SolverOptions o;
    o.algorithm = algo;
    o.max_evals = 400;
    MultiStartOptions ms;
    ms.starts = 2;
    ms.threads = 1;
    const OptimizeResult r = optimize(s, o, ms);
    ASSERT_TRUE(r.found) << algo;
    // Checked on a fresh evaluation, not on what the solver reported: the bound holds (to the
    // problem's relative constraint tolerance) and the objective improved on the start.
    const PointEval best = evaluate_point(s, r.best.x);
    EXPECT_TRUE(best.feasible) << algo;
    EXPECT_LE(best.metrics.peak_thetadot_rad_per_s, cap * (1 + s.constraint_tol)) << algo;
    EXPECT_LT(best.objective, start.objective) << algo;
  }
}

}  // namespace
}  // namespace spm::optim
