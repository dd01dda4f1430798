// Whole-trajectory evaluation: the paper baseline, metrics against the series, infeasibility.
#include <gtest/gtest.h>

#include <iostream>

#include "../test_util.hpp"
#include "spm/evaluate.hpp"
#include "spm/studies/baseline.hpp"

namespace spm {
namespace {

TEST(Evaluate, PaperBaselineIsFeasibleOverAll651Samples) {
  const Model model(studies::paper_baseline_design());
  const auto samples = sample(HarmonicTrajectory::paper(), studies::paper_time_grid());
  Data data(model);
  TimeSeries series;
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{}, &series);
  ASSERT_TRUE(ev.feasible) << ev.infeasibility.message();
  const Metrics& m = ev.metrics;
  EXPECT_EQ(m.samples, 651u);
  EXPECT_EQ(m.split_samples, 651u);  // |sin phi| >= 0.048 on this path
  EXPECT_EQ(series.t.size(), 651u);
  // Smooth, singularity-free rates (the paper's Fig. 4 finding): the margins stay large.
  EXPECT_GT(m.serial_margin, 0.5);
  EXPECT_GT(m.parallel_margin, 0.5);
  EXPECT_LT(m.max_cond, 3.0);
  std::cout << "paper baseline (densities 1 kg/m, 1 kg/m, 1 kg/m^3): peak torque "
            << m.peak_torque_Nm << " N m, RMS torque " << m.rms_torque_Nm
            << " N m, condition number " << m.min_cond << " .. " << m.max_cond
            << ", gravity share of RMS " << m.gravity_rms_share << "\n";
}

TEST(Evaluate, MetricsMatchTheTimeSeries) {
  const Model model(studies::paper_baseline_design());
  const auto samples = sample(HarmonicTrajectory::paper(), studies::paper_time_grid());
  Data data(model);
  TimeSeries s;
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{}, &s);
  ASSERT_TRUE(ev.feasible);
  double peak = 0, sq = 0, inv = 0, maxc = 0, energy = 0, sqg = 0;
  for (std::size_t k = 0; k < s.t.size(); ++k) {
    peak = std::max(peak, s.tau[k].cwiseAbs().maxCoeff());
    sq += s.tau[k].squaredNorm();
    sqg += s.tau_grav[k].squaredNorm();
    inv += 1 / s.cond[k];
    maxc = std::max(maxc, s.cond[k]);
    // Split terms add up to the total.
    EXPECT_LT((s.tau_acc[k] + s.tau_vel[k] + s.tau_grav[k] - s.tau[k]).norm(), 1e-12);
    if (k > 0) {
      const double p0 = s.tau[k - 1].cwiseProduct(s.thetadot[k - 1]).cwiseAbs().sum();
      const double p1 = s.tau[k].cwiseProduct(s.thetadot[k]).cwiseAbs().sum();
      energy += 0.5 * (s.t[k] - s.t[k - 1]) * (p0 + p1);
    }
  }
  const double n = static_cast<double>(s.t.size());
  EXPECT_DOUBLE_EQ(ev.metrics.peak_torque_Nm, peak);
  EXPECT_NEAR(ev.metrics.rms_torque_Nm, std::sqrt(sq / (3 * n)), 1e-13);
  EXPECT_NEAR(ev.metrics.rms_tau_grav_Nm, std::sqrt(sqg / (3 * n)), 1e-13);
  EXPECT_NEAR(ev.metrics.mean_inverse_cond, inv / n, 1e-15);
  EXPECT_DOUBLE_EQ(ev.metrics.max_cond, maxc);
  EXPECT_NEAR(ev.metrics.energy_J, energy, 1e-12 * energy);
  EXPECT_NEAR(ev.metrics.moving_mass_kg,
              6 * std::numbers::pi / 2 + std::sqrt(3.0) / 4 * 0.25 * std::cos(std::numbers::pi / 6),
              1e-14);
  // Without the series and without the split the metrics do not change.
  EvalOptions fast;
  fast.compute_split = false;
  const Evaluation ev2 = evaluate_trajectory(model, data, samples, fast);
  EXPECT_EQ(ev2.metrics.rms_torque_Nm, ev.metrics.rms_torque_Nm);
  EXPECT_EQ(ev2.metrics.max_cond, ev.metrics.max_cond);
  EXPECT_EQ(ev2.metrics.split_samples, 0u);
}

TEST(Evaluate, ReportsTheFirstInfeasibleSampleWithReasonTimeAndLeg) {
  // Short arcs on a tilted path: the legs run out of reach part way.
  DesignParams p = studies::paper_baseline_design();
  p.alpha1 = p.alpha2 = 55 * test::kDeg;
  const Model model(p);
  using Fn = HarmonicTerm::Fn;
  const HarmonicTrajectory traj({HarmonicAngle{0, {{Fn::Sin, 1.0, 1.0, 0}}},
                                 HarmonicAngle{0.05, {{Fn::Sin, 0.6, 1.0, 0}}},
                                 HarmonicAngle{0, {{Fn::Sin, -1.0, 1.0, 0}}}});
  const auto samples = sample(traj, TimeGrid{0, 3, 0.01});
  Data data(model);
  TimeSeries s;
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{}, &s);
  ASSERT_FALSE(ev.feasible);
  EXPECT_TRUE(ev.infeasibility.reason == Reason::NoIkRoot ||
              ev.infeasibility.reason == Reason::SerialSingularity);
  EXPECT_GE(ev.infeasibility.leg, 0);
  EXPECT_GT(ev.infeasibility.t, 0);
  EXPECT_EQ(s.t.size(), ev.metrics.samples);  // the series stops before the bad sample
  EXPECT_NEAR(ev.infeasibility.t, static_cast<double>(ev.metrics.samples) * 0.01, 1e-12);
  // The reported leg really has no regular root there.
  const auto& bad = samples[ev.metrics.samples];
  Data d2(model);
  const KinStatus st = inverse_kinematics(model, d2, bad.Rp);
  if (st == KinStatus::Ok) {
    jacobian(model, d2);
    EXPECT_LT(d2.serial_measure[ev.infeasibility.leg], EvalOptions{}.serial_tol);
  } else {
    EXPECT_EQ(d2.ik_leg, ev.infeasibility.leg);
  }
  std::cout << ev.infeasibility.message() << "\n";
  EXPECT_NE(ev.infeasibility.message().find("leg"), std::string::npos);
  // No NaN reaches the metrics.
  EXPECT_TRUE(std::isfinite(ev.metrics.rms_torque_Nm) && std::isfinite(ev.metrics.max_cond));
}

TEST(Evaluate, ParallelSingularityIsInfeasible) {
  // alpha2 = 90 deg, gamma = 90 - tiny: the platform axes are nearly coplanar; at the pose
  // where all w_i coincide with the platform normal, det A = 0. A huge tolerance stands in.
  const Model model(studies::paper_baseline_design());
  const auto samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 1, 0.1});
  Data data(model);
  EvalOptions o;
  o.parallel_tol = 0.99;  // every pose of the baseline is "too close" to singular
  const Evaluation ev = evaluate_trajectory(model, data, samples, o);
  EXPECT_FALSE(ev.feasible);
  EXPECT_EQ(ev.infeasibility.reason, Reason::ParallelSingularity);
  EXPECT_EQ(ev.infeasibility.t, 0.0);
  EXPECT_EQ(ev.infeasibility.leg, -1);
}

TEST(Evaluate, SplitIsUndefinedWhereSinPhiVanishesButTheTotalIsNot) {
  // phi crosses zero at t = 0.5: the Euler rates degenerate there, the mechanism does not.
  using Fn = HarmonicTerm::Fn;
  const HarmonicTrajectory traj(
      {HarmonicAngle{0, {{Fn::Sin, 0.3, 1.0, 0}}},
       HarmonicAngle{0, {{Fn::Sin, 0.2, std::numbers::pi, -std::numbers::pi / 2}}},
       HarmonicAngle{0, {{Fn::Sin, -0.3, 1.0, 0}}}});
  // phi = 0.2 sin(pi t - pi/2) = -0.2 cos(pi t): zero at t = 0.5 exactly.
  const Model model(studies::paper_baseline_design());
  const auto samples = sample(traj, TimeGrid{0, 1, 0.25});
  Data data(model);
  TimeSeries s;
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{}, &s);
  ASSERT_TRUE(ev.feasible) << ev.infeasibility.message();
  ASSERT_EQ(s.t.size(), 5u);
  EXPECT_EQ(s.split_defined[2], 0);
  EXPECT_TRUE(std::isnan(s.tau_acc[2][0]));
  EXPECT_TRUE(s.tau[2].allFinite());
  EXPECT_EQ(s.split_defined[1], 1);
  EXPECT_EQ(ev.metrics.split_samples, 4u);
  // The total at the singular Euler pose is continuous with its neighbours in time.
  const auto fine = sample(traj, TimeGrid{0.5 - 1e-6, 0.5 + 1e-6, 1e-6});
  TimeSeries f;
  ASSERT_TRUE(evaluate_trajectory(model, data, fine, EvalOptions{}, &f).feasible);
  EXPECT_LT((f.tau[1] - 0.5 * (f.tau[0] + f.tau[2])).norm(), 1e-8);
}

TEST(Evaluate, NonFiniteInputIsReportedNotPropagated) {
  const Model model(studies::paper_baseline_design());
  std::vector<PoseSample> samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 0.05, 0.01});
  samples[3].omega[1] = std::numeric_limits<double>::quiet_NaN();
  Data data(model);
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{});
  EXPECT_FALSE(ev.feasible);
  EXPECT_EQ(ev.infeasibility.reason, Reason::NonFiniteInput);
  EXPECT_NEAR(ev.infeasibility.t, 0.03, 1e-15);
  EXPECT_EQ(ev.metrics.samples, 3u);
}

TEST(Evaluate, BranchJumpBetweenSamplesIsCaught) {
  // Same poses, but the samples claim zero velocity while theta moves: a jump.
  const Model model(studies::paper_baseline_design());
  std::vector<PoseSample> samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.5});
  for (auto& s : samples)
    s = make_pose_sample(s.t, s.x, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  Data data(model);
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{});
  EXPECT_FALSE(ev.feasible);
  EXPECT_EQ(ev.infeasibility.reason, Reason::BranchJump);
  EXPECT_GE(ev.infeasibility.leg, 0);
}

TEST(Evaluate, OptionsValidateCollectsEveryError) {
  EvalOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.serial_tol = -1;
  o.branch_jump_tol_rad = 0;
  o.parallel_tol = NAN;
  EXPECT_EQ(o.validate().size(), 3u);
}

}  // namespace
}  // namespace spm
