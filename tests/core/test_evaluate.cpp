// Whole-trajectory evaluation: the paper baseline, metrics against the series, infeasibility.
#include <gtest/gtest.h>

#include <sstream>

#include <iostream>

#include "../test_util.hpp"
#include "spm/euler.hpp"
#include "spm/evaluate.hpp"
#include "spm/lagrange.hpp"
#include "spm/paper.hpp"

namespace spm {
namespace {

TEST(Evaluate, PaperBaselineIsFeasibleOverAll651Samples) {
  const Model model(paper_design());
  const auto samples = sample(HarmonicTrajectory::paper(), paper_time_grid());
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
  const Model model(paper_design());
  const auto samples = sample(HarmonicTrajectory::paper(), paper_time_grid());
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
  DesignParams p = paper_design();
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
  // The pose of the bad sample, in degrees, beside its time.
  EXPECT_EQ(ev.infeasibility.x, bad.x);
  std::ostringstream pose;
  pose.precision(6);
  pose << "(psi, phi, delta = " << bad.x[0] / test::kDeg << ", " << bad.x[1] / test::kDeg << ", "
       << bad.x[2] / test::kDeg << " deg)";
  EXPECT_NE(ev.infeasibility.message().find(pose.str()), std::string::npos)
      << ev.infeasibility.message() << " lacks " << pose.str();
  // No NaN reaches the metrics.
  EXPECT_TRUE(std::isfinite(ev.metrics.rms_torque_Nm) && std::isfinite(ev.metrics.max_cond));
}

TEST(Evaluate, ParallelSingularityIsInfeasible) {
  // alpha2 = 90 deg, gamma = 90 - tiny: the platform axes are nearly coplanar; at the pose
  // where all w_i coincide with the platform normal, det A = 0. A huge tolerance stands in.
  const Model model(paper_design());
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
  const Model model(paper_design());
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
  const Model model(paper_design());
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
  const Model model(paper_design());
  std::vector<PoseSample> samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.5});
  for (auto& s : samples)
    s = make_pose_sample(s.t, s.x, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  Data data(model);
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{});
  EXPECT_FALSE(ev.feasible);
  EXPECT_EQ(ev.infeasibility.reason, Reason::BranchJump);
  EXPECT_GE(ev.infeasibility.leg, 0);
}

TEST(Evaluate, OptionsValidateCollectsEveryErrorAndTheEntryPointEnforcesIt) {
  EvalOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.serial_tol = -1;
  o.branch_jump_tol_rad = 0;
  o.parallel_tol = NAN;
  o.split_sin_phi_tol = 2;  // a tolerance on |sin(phi)|, at most 1
  const auto e = o.validate();
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].field, "serial_tol");
  EXPECT_EQ(e[0].message, "-1 is out of range: expected a finite number [0, 1]");
  EXPECT_EQ(e[1].field, "parallel_tol");
  EXPECT_EQ(e[2].field, "split_sin_phi_tol");
  EXPECT_EQ(e[3].field, "branch_jump_tol_rad");
  EXPECT_EQ(e[3].message, "0 is out of range: expected a finite number (0, 2]");
  // The validator the tests cover is the one every caller meets.
  const Model model(paper_design());
  Data data(model);
  const auto samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 1, 0.1});
  try {
    evaluate_trajectory(model, data, samples, o);
    FAIL() << "invalid options were taken";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("invalid EvalOptions: serial_tol: -1 is out of range"),
              std::string::npos)
        << ex.what();
  }
}

}  // namespace
}  // namespace spm

namespace spm {
namespace {

HarmonicTrajectory scaled_paper(double sc) {
  using Fn = HarmonicTerm::Fn;
  return HarmonicTrajectory({HarmonicAngle{0, {{Fn::Sin, 0.56 * sc, 1.2, -59.9}}},
                             HarmonicAngle{0, {{Fn::Cos, -0.4 * sc, 0.4, -20}}},
                             HarmonicAngle{0, {{Fn::Sin, -0.36 * sc, 0.6, -30}}}});
}

TEST(Evaluate, ParallelSingularityCrossedBetweenSamplesIsInfeasible) {
  // A design whose det A changes sign between t = 2.30 and 2.31 s on the paper path x 1.25
  // (found by review): no sample lands near det A = 0, so only the sign test sees it.
  DesignParams p;
  p.alpha1 = 119.4 * test::kDeg;
  p.alpha2 = 62.0 * test::kDeg;
  p.beta = 23.6 * test::kDeg;
  p.gamma = 50.0 * test::kDeg;
  p.mode = {1, -1, 1};
  const Model model(p);
  const auto samples = sample(scaled_paper(1.25), TimeGrid{0, 6.5, 0.01});
  Data data(model);
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{});
  EXPECT_FALSE(ev.feasible);
  EXPECT_EQ(ev.infeasibility.reason, Reason::ParallelSingularity);
  EXPECT_NEAR(ev.infeasibility.t, 2.31, 1e-9);
  EXPECT_EQ(ev.infeasibility.leg, -1);
}

TEST(Evaluate, OverflowingMetricsAreNonFiniteNotFeasible) {
  DesignParams p = paper_design();
  p.rho1 = p.rho2 = 1e160;  // torques ~1e160: their squares overflow
  const Model model(p);
  const auto samples = sample(HarmonicTrajectory::paper(), paper_time_grid());
  Data data(model);
  const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{});
  EXPECT_FALSE(ev.feasible);
  EXPECT_EQ(ev.infeasibility.reason, Reason::NonFiniteInput);
  // Reported at the last sample, with its pose (the sums overflow only there).
  EXPECT_EQ(ev.infeasibility.t, samples.back().t);
  EXPECT_EQ(ev.infeasibility.x, samples.back().x);
  // Derived constants that overflow are rejected when the model is built.
  p.rhoP = 1e308;
  p.radius = 10;
  EXPECT_THROW(Model{p}, DesignError);
}

TEST(Evaluate, EmptyTrajectoryIsNotFeasible) {
  const Model model(paper_design());
  Data data(model);
  const Evaluation ev =
      evaluate_trajectory(model, data, std::span<const PoseSample>{}, EvalOptions{});
  EXPECT_FALSE(ev.feasible);
  EXPECT_EQ(ev.infeasibility.reason, Reason::EmptyTrajectory);
}

TEST(Evaluate, EveryMetricMatchesAnIndependentPassOverTheSamples) {
  std::mt19937_64 rng(41);
  const auto samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.05});
  int checked = 0;
  for (int n = 0; n < 40 && checked < 5; ++n) {
    const DesignParams p = test::random_design(rng);
    const Model model(p);
    Data data(model);
    TimeSeries s;
    EvalOptions reference;  // the scalar path: bit for bit the per-sample pass below
    reference.simd = SimdIsa::Scalar;
    const Evaluation ev = evaluate_trajectory(model, data, samples, reference, &s);
    if (!ev.feasible) continue;
    ++checked;
    Eigen::Vector3d peak = Eigen::Vector3d::Zero(), sq = Eigen::Vector3d::Zero();
    double minc = 1e300, maxc = 0, peak_rate = 0, serial = 1e300, parallel = 1e300, sqg = 0,
           sqt = 0;
    Data d(model);
    for (std::size_t k = 0; k < samples.size(); ++k) {
      ASSERT_TRUE(evaluate_sample(model, d, samples[k], EvalOptions{}).ok());
      for (int i = 0; i < 3; ++i) {
        peak[i] = std::max(peak[i], std::abs(d.tau[i]));
        sq[i] += d.tau[i] * d.tau[i];
        peak_rate = std::max(peak_rate, std::abs(d.thetadot[i]));
        serial = std::min(serial, d.serial_measure[i]);
      }
      parallel = std::min(parallel, d.parallel_measure);
      minc = std::min(minc, d.cond);
      maxc = std::max(maxc, d.cond);
      sqg += d.tau_grav.squaredNorm();
      sqt += d.tau.squaredNorm();
      // The series carries the split of each sample; it matches the Lagrange formulation.
      if (k % 40 == 0) {
        const lagrange::Terms L =
            lagrange::terms(p, samples[k].x, samples[k].xdot, samples[k].xddot);
        ASSERT_TRUE(L.ok);
        const double scale = L.tau_acc.norm() + L.tau_vel.norm() + L.tau_grav.norm();
        EXPECT_LT((s.tau_acc[k] - L.tau_acc).norm(), 1e-9 * scale);
        EXPECT_LT((s.tau_vel[k] - L.tau_vel).norm(), 1e-9 * scale);
        EXPECT_LT((s.tau_grav[k] - L.tau_grav).norm(), 1e-9 * scale);
      }
    }
    const Metrics& m = ev.metrics;
    const double N = static_cast<double>(samples.size());
    EXPECT_EQ(m.peak_torque_per_joint_Nm, peak);
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(m.rms_torque_per_joint_Nm[i], std::sqrt(sq[i] / N), 1e-12 * peak[i]);
    EXPECT_EQ(m.min_cond, minc);
    EXPECT_EQ(m.max_cond, maxc);
    EXPECT_EQ(m.peak_thetadot_rad_per_s, peak_rate);
    EXPECT_EQ(m.serial_margin, serial);
    EXPECT_EQ(m.parallel_margin, parallel);
    EXPECT_NEAR(m.gravity_rms_share, std::sqrt(sqg / sqt), 1e-12);
    EXPECT_GT(m.serial_margin, 0);
    EXPECT_LE(m.serial_margin, 1);
    EXPECT_GT(m.parallel_margin, 0);
    EXPECT_LE(m.parallel_margin, 1);
  }
  EXPECT_EQ(checked, 5);
}

TEST(Evaluate, SingularityMeasuresAreNormalizedToOne) {
  // |B_ii| <= sin a1 sin a2 and |det A| <= sin(a2)^3 (Hadamard), with equality at orthogonal axes.
  std::mt19937_64 rng(42);
  for (int n = 0; n < 200; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    ASSERT_EQ(c.ik, KinStatus::Ok);  // the case ran jacobian at the pose
    EXPECT_LE(c.d.serial_measure.maxCoeff(), 1 + 1e-12);
    EXPECT_LE(c.d.parallel_measure, 1 + 1e-12);
    EXPECT_NEAR(
        c.d.serial_measure[0],
        std::abs(c.model.u[0].cross(c.d.w[0]).dot(c.d.v[0])) / (c.model.s_a1 * c.model.s_a2),
        1e-14);
  }
  DesignParams agile;
  agile.beta = agile.gamma = std::acos(1 / std::sqrt(3.0));
  const Model model(agile);
  Data d(model);
  ASSERT_EQ(inverse_kinematics(model, d, test::expmap(Eigen::Vector3d(0, 0, std::numbers::pi / 3))),
            KinStatus::Ok);
  jacobian(model, d);
  EXPECT_NEAR(d.parallel_measure, 1.0, 1e-12);
  EXPECT_NEAR(d.serial_measure.minCoeff(), 1.0, 1e-12);
}

TEST(Evaluate, GravityActsDownwardsOnThePotentialEnergy) {
  // Platform only (links of negligible density), gravity -9.81 z: V = m_P 9.81 z_c with the
  // centre of mass at Rp (0, 0, 3/4 R cos gamma), positive when it is above O.
  DesignParams p = paper_design();
  p.rho1 = p.rho2 = 1e-30;
  p.rhoP = 500;
  p.radius = 0.4;
  const Model model(p);
  EXPECT_EQ(model.gravity, p.gravity);
  Data d(model);
  const Eigen::Matrix3d Rp = rotation_zxz(0.3, 0.4, -0.2);
  ASSERT_EQ(inverse_kinematics(model, d, Rp), KinStatus::Ok);
  const double zc = (Rp * Eigen::Vector3d(0, 0, 0.75 * 0.4 * std::cos(p.gamma)))[2];
  ASSERT_GT(zc, 0);
  EXPECT_NEAR(potential_energy(model, d), model.platform_mass * 9.81 * zc, 1e-12);
}

}  // namespace
}  // namespace spm
