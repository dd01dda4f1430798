// Inverse dynamics: virtual power against the AD Lagrange formulation, power balance, statics,
// symmetry and invariance (docs/CONVENTIONS.md section 5).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "../test_util.hpp"
#include "spm/dynamics.hpp"
#include "spm/euler.hpp"
#include "spm/lagrange.hpp"

namespace spm {
namespace {

// Both sides are exact to rounding; the Lagrange side solves with J_x = J G_T, whose
// conditioning (|sin phi| >= 0.2, margins >= 0.1) costs a few digits: 1e-9 relative.
constexpr double kAgree = 1e-9;

TEST(Dynamics, VirtualPowerEqualsLagrangeWithSplit) {
  std::mt19937_64 rng(31);
  double worst = 0, worst_split = 0;
  for (int n = 0; n < 60; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    const DesignParams& p = c.p;
    const Eigen::Vector3d& x = c.x;
    const Model& model = c.model;
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * 2, xdd = Eigen::Vector3d::Random() * 5;
    test::FullSample f(model);
    ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, xdd));
    const lagrange::Terms L = lagrange::terms(p, x, xd, xdd);
    ASSERT_TRUE(L.ok);
    const double e = test::rel_err(f.d.tau, L.tau);
    worst = std::max(worst, e);
    EXPECT_LT(e, kAgree) << "fast " << f.d.tau.transpose() << " lagrange " << L.tau.transpose();
    // J_x = J G_T: the AD Jacobian of IK in Euler coordinates.
    EXPECT_LT(test::rel_err(Eigen::Matrix3d(f.d.J * G_T(x[0], x[1])), L.J_x), kAgree);
    // Each term of the split, relative to the size of the split.
    const double scale = L.tau_acc.norm() + L.tau_vel.norm() + L.tau_grav.norm();
    for (const auto& [a, b] : {std::pair{f.d.tau_acc, L.tau_acc}, std::pair{f.d.tau_vel, L.tau_vel},
                               std::pair{f.d.tau_grav, L.tau_grav}}) {
      const double es = (a - b).cwiseAbs().maxCoeff() / scale;
      worst_split = std::max(worst_split, es);
      EXPECT_LT(es, kAgree);
    }
    // Kinetic and potential energy of both formulations.
    EXPECT_NEAR(kinetic_energy(model, f.d), L.T, 1e-12 * std::max(1.0, std::abs(L.T)));
    EXPECT_NEAR(potential_energy(model, f.d), L.V, 1e-12 * std::max(1.0, std::abs(L.V)));
  }
  std::cout << "worst relative difference: total " << worst << ", split " << worst_split << "\n";
}

TEST(Dynamics, LagrangeMassMatrixIsSymmetricPositiveDefinite) {
  std::mt19937_64 rng(32);
  const test::RegularCase c = test::random_regular_case(rng);
  const lagrange::Terms L =
      lagrange::terms(c.p, c.x, Eigen::Vector3d(0.3, -0.2, 0.5), Eigen::Vector3d::Zero());
  ASSERT_TRUE(L.ok);
  EXPECT_LT((L.M - L.M.transpose()).norm(), 1e-12 * L.M.norm());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(L.M).eigenvalues().minCoeff(), 0);
  // T = 1/2 xdot^T M xdot.
  const Eigen::Vector3d xd(0.3, -0.2, 0.5);
  EXPECT_NEAR(L.T, 0.5 * xd.dot(L.M * xd), 1e-13 * L.T);
}

TEST(Dynamics, PowerBalanceAlongTrajectory) {
  // tau . thetadot = d(T + V)/dt, with d/dt by a 4th-order central difference (h = 1e-3:
  // truncation ~ h^4 E''''' ~ 1e-12, rounding ~ 1e-16 E / h ~ 1e-13).
  std::mt19937_64 rng(33);
  const HarmonicTrajectory traj = HarmonicTrajectory::paper();
  int checked = 0;
  for (int n = 0; n < 10; ++n) {
    const Model model(test::random_design(rng));
    for (const auto& [P, dE] : test::power_balance(model, traj)) {
      EXPECT_NEAR(P, dE, 1e-8 * std::max(1.0, std::abs(P)));
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
}

TEST(Dynamics, StaticsEqualsGravityTermAndVirtualWork) {
  std::mt19937_64 rng(34);
  for (int n = 0; n < 40; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    const Model& model = c.model;
    const Eigen::Vector3d& x = c.x;
    test::FullSample f(model);
    ASSERT_TRUE(
        test::evaluate_full(model, f, 0, x, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
    EXPECT_LT(test::rel_err(f.d.tau, f.d.tau_grav), 1e-14);
    EXPECT_LT(f.d.tau_acc.norm() + f.d.tau_vel.norm(), 1e-13 * f.d.tau.norm());
    // Virtual work: J^T tau = grad of V over small rotations exp(r) Rp (central differences).
    const double h = 1e-5;
    Eigen::Vector3d grad;
    Data dd(model);
    for (int j = 0; j < 3; ++j) {
      double V[2];
      for (int sgn = 0; sgn < 2; ++sgn) {
        const Eigen::Vector3d r = Eigen::Vector3d::Unit(j) * (sgn ? -h : h);
        ASSERT_EQ(inverse_kinematics(model, dd, test::expmap(r) * f.s.Rp), KinStatus::Ok);
        V[sgn] = potential_energy(model, dd);
      }
      grad[j] = (V[0] - V[1]) / (2 * h);
    }
    const Eigen::Vector3d JTtau = f.d.J.transpose() * f.d.tau;
    EXPECT_LT((JTtau - grad).norm(), 1e-7 * std::max(1.0, grad.norm()));
  }
}

TEST(Dynamics, RotatingTheTrajectoryBy120DegreesPermutesTheLegs) {
  std::mt19937_64 rng(35);
  const double third = 2 * std::numbers::pi / 3;
  const auto samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.5});
  for (int n = 0; n < 10; ++n) {
    DesignParams p;
    for (;;) {  // a design that follows the whole trajectory
      p = test::random_design(rng);
      Data d(Model{p});
      if (evaluate_trajectory(Model{p}, d, samples, EvalOptions{}).feasible) break;
    }
    p.gravity = Eigen::Vector3d(0, 0, -9.81);  // the symmetry needs gravity along z
    for (auto& xi : p.theta_reference) xi = test::uniform(rng, -1, 1);
    DesignParams q = p;  // leg i+1 of q plays leg i of p
    for (int i = 0; i < 3; ++i) {
      q.mode[(i + 1) % 3] = p.mode[i];
      q.theta_reference[(i + 1) % 3] = p.theta_reference[i];
    }
    const Model mp(p), mq(q);
    test::FullSample fp(mp), fq(mq);
    const HarmonicTrajectory traj = HarmonicTrajectory::paper();
    int checked = 0;
    for (double t = 0; t <= 6.5; t += 0.5) {
      Eigen::Vector3d x, xd, xdd;
      traj.evaluate(t, x, xd, xdd);
      if (!test::evaluate_full(mp, fp, t, x, xd, xdd)) continue;
      // Rz(120) Rp Rz(-120) in ZXZ angles: psi + 120 deg, delta - 120 deg.
      const Eigen::Vector3d xr = x + Eigen::Vector3d(third, 0, -third);
      ASSERT_TRUE(test::evaluate_full(mq, fq, t, xr, xd, xdd));
      for (int i = 0; i < 3; ++i) {
        const int j = (i + 1) % 3;
        EXPECT_NEAR(fq.d.tau[j], fp.d.tau[i], 1e-11 * std::max(1.0, fp.d.tau.norm()));
        EXPECT_NEAR(fq.d.thetadot[j], fp.d.thetadot[i], 1e-12);
        EXPECT_NEAR(std::remainder(fq.d.theta[j] - fp.d.theta[i], 2 * std::numbers::pi), 0, 1e-12);
        EXPECT_NEAR(fq.d.tau_grav[j], fp.d.tau_grav[i], 1e-11 * std::max(1.0, fp.d.tau.norm()));
      }
      EXPECT_NEAR(fq.d.cond, fp.d.cond, 1e-12 * fp.d.cond);
      ++checked;
    }
    EXPECT_EQ(checked, 14);
  }
}

TEST(Dynamics, ReferenceVectorsDoNotChangeTorquesOrRates) {
  std::mt19937_64 rng(36);
  const HarmonicTrajectory traj = HarmonicTrajectory::paper();
  for (int n = 0; n < 10; ++n) {
    const DesignParams p = test::random_design(rng);
    DesignParams q = p;
    for (auto& xi : q.theta_reference) xi = test::uniform(rng, -3, 3);
    const Model mp(p), mq(q);
    test::FullSample fp(mp), fq(mq);
    for (double t = 0; t <= 6.5; t += 0.25) {
      Eigen::Vector3d x, xd, xdd;
      traj.evaluate(t, x, xd, xdd);
      if (!test::evaluate_full(mp, fp, t, x, xd, xdd)) continue;
      ASSERT_TRUE(test::evaluate_full(mq, fq, t, x, xd, xdd));
      const double scale = std::max(1.0, fp.d.tau.norm());
      EXPECT_LT((fq.d.tau - fp.d.tau).norm(), 1e-12 * scale);
      EXPECT_LT((fq.d.tau_acc - fp.d.tau_acc).norm(), 1e-12 * scale);
      EXPECT_LT((fq.d.thetadot - fp.d.thetadot).norm(), 1e-12);
      EXPECT_LT((fq.d.thetaddot - fp.d.thetaddot).norm(), 1e-11);
      // The angles themselves shift by -xi_i.
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(std::remainder(fq.d.theta[i] - fp.d.theta[i] + q.theta_reference[i],
                                   2 * std::numbers::pi),
                    0, 1e-12);
    }
  }
}

}  // namespace
}  // namespace spm
