// Inverse kinematics, Jacobian, conditioning and passive rates (docs/CONVENTIONS.md section 3).
#include <gtest/gtest.h>

#include <Eigen/SVD>

#include "../test_util.hpp"
#include "spm/euler.hpp"
#include "spm/kinematics.hpp"

namespace spm {
namespace {

TEST(InverseKinematics, RoundTripBothRootsAndModeSigns) {
  std::mt19937_64 rng(21);
  int checked = 0;
  for (int n = 0; n < 200; ++n) {
    const DesignParams p = test::random_design(rng);
    const Model model(p);
    const Eigen::Matrix3d Rp = test::expmap(Eigen::Vector3d::Random() * 0.8);
    for (int i = 0; i < 3; ++i) {
      std::array<double, 2> theta;
      if (!leg_ik_roots(model, i, Rp, theta)) continue;
      const Eigen::Vector3d v = Rp * model.v0[i];
      for (int k = 0; k < 2; ++k) {
        const double th = theta[k];
        const Eigen::Vector3d w =
            model.c_a1 * model.u[i] +
            model.s_a1 * (std::cos(th) * model.x[i] + std::sin(th) * model.y[i]);
        // Closure w . v = cos(alpha2), to rounding of unit vectors.
        EXPECT_NEAR(w.dot(v), model.c_a2, 1e-13);
        EXPECT_NEAR(w.dot(model.u[i]), model.c_a1, 1e-14);
        // Root k has mode +1 (k = 0) or -1 (k = 1): sign((u x w) . v).
        const double B = model.u[i].cross(w).dot(v);
        EXPECT_EQ(B > 0 ? 1 : -1, k == 0 ? 1 : -1) << "B = " << B;
      }
      EXPECT_GT(std::abs(std::remainder(theta[0] - theta[1], 2 * std::numbers::pi)), 1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 300);
}

TEST(InverseKinematics, DataMatchesRequestedModes) {
  std::mt19937_64 rng(22);
  for (int n = 0; n < 50; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    ASSERT_EQ(c.ik, KinStatus::Ok);
    const Model& model = c.model;
    const Data& d = c.d;
    for (int i = 0; i < 3; ++i) {
      const double B = model.u[i].cross(d.w[i]).dot(d.v[i]);
      EXPECT_NEAR(B, d.Bdiag[i], 1e-13);
      EXPECT_EQ(B > 0 ? 1 : -1, model.mode[i]);
      EXPECT_NEAR(d.w[i].dot(d.v[i]), model.c_a2, 1e-13);
      EXPECT_NEAR(d.n_dist[i].norm(), 1, 1e-13);
    }
  }
}

TEST(InverseKinematics, ReportsInfeasiblePoses) {
  // alpha1 + alpha2 < angle(u_i, v_i) cannot close the leg: u_1 points down at beta = 45 deg,
  // v_1 up at gamma = 30 deg, 105 deg apart at Rp = I; arcs of 40 + 40 deg cannot reach.
  DesignParams p;
  p.alpha1 = p.alpha2 = 40 * test::kDeg;
  const Model model(p);
  Data d(model);
  EXPECT_EQ(inverse_kinematics(model, d, Eigen::Matrix3d::Identity()), KinStatus::NoIkRoot);
  EXPECT_EQ(d.ik_leg, 0);
  std::array<double, 2> theta;
  EXPECT_FALSE(leg_ik_roots(model, 1, Eigen::Matrix3d::Identity(), theta));
  // Only leg 3 out of reach: tilt the platform so that v_3 moves away from u_3.
  DesignParams q;
  q.alpha1 = q.alpha2 = 60 * test::kDeg;
  const Model m2(q);
  Data d2(m2);
  bool found = false;
  for (double a = 0; a < 2 * std::numbers::pi && !found; a += 0.01) {
    const Eigen::Matrix3d Rp = test::expmap(Eigen::Vector3d(std::cos(a), std::sin(a), 0) * 0.5);
    if (inverse_kinematics(m2, d2, Rp) == KinStatus::NoIkRoot && d2.ik_leg == 2) {
      found = true;
      // Legs 0 and 1 individually do have roots there.
      std::array<double, 2> th;
      EXPECT_TRUE(leg_ik_roots(m2, 0, Rp, th));
      EXPECT_TRUE(leg_ik_roots(m2, 1, Rp, th));
      EXPECT_FALSE(leg_ik_roots(m2, 2, Rp, th));
    }
  }
  EXPECT_TRUE(found);
}

TEST(InverseKinematics, DoubleRootIsASerialSingularity) {
  // alpha1 + alpha2 = angle(u, v) exactly: the leg is stretched, one double root.
  DesignParams p;
  p.beta = 45 * test::kDeg;
  p.gamma = 30 * test::kDeg;
  p.alpha1 = 60 * test::kDeg;
  p.alpha2 = 45 * test::kDeg;  // 60 + 45 = 105 = 180 - 45 - 30
  const Model model(p);
  double c, s, B;
  const KinStatus st = leg_ik(model, 0, model.v0[0], 1, c, s, B);
  // Rounding may land on either side of the tangency; never a regular root with a margin.
  if (st == KinStatus::Ok)
    EXPECT_LT(std::abs(B), 1e-7);
  else
    EXPECT_TRUE(st == KinStatus::SerialSingularity || st == KinStatus::NoIkRoot);
}

TEST(Jacobian, MatchesFiniteDifferencesOfIk) {
  std::mt19937_64 rng(23);
  for (int n = 0; n < 100; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    ASSERT_EQ(c.ik, KinStatus::Ok);
    const Model& model = c.model;
    const Eigen::Matrix3d& Rp = c.Rp;
    const Data& d = c.d;
    Data dp(model), dm(model);
    const Eigen::Vector3d omega = Eigen::Vector3d::Random();
    // Central differences of theta along the rotation exp(h omega) Rp, Richardson-extrapolated
    // (h = 1e-4 and h/2): truncation O(h^4) ~ 1e-15, rounding ~ 1e-16 / h ~ 1e-12.
    auto central = [&](double h, Eigen::Vector3d& fd) {
      if (inverse_kinematics(model, dp, test::expmap(h * omega) * Rp) != KinStatus::Ok)
        return false;
      if (inverse_kinematics(model, dm, test::expmap(-h * omega) * Rp) != KinStatus::Ok)
        return false;
      for (int i = 0; i < 3; ++i)
        fd[i] = std::remainder(dp.theta[i] - dm.theta[i], 2 * std::numbers::pi) / (2 * h);
      return true;
    };
    Eigen::Vector3d fd1, fd2;
    ASSERT_TRUE(central(1e-4, fd1));
    ASSERT_TRUE(central(5e-5, fd2));
    const Eigen::Vector3d fd = (4 * fd2 - fd1) / 3;
    const Eigen::Vector3d Jw = d.J * omega;
    EXPECT_LT((Jw - fd).norm(), 1e-8 * std::max(1.0, Jw.norm()));
  }
}

TEST(Jacobian, ConditionNumberMatchesSvd) {
  std::mt19937_64 rng(24);
  for (int n = 0; n < 200; ++n) {
    test::RegularCase c = test::random_regular_case(rng);
    ASSERT_EQ(c.ik, KinStatus::Ok);
    const Model& model = c.model;
    Data& d = c.d;
    const double kappa = condition_number(model, d);
    // Dynamic-size SVD (a different code path from the closed form under test).
    const Eigen::VectorXd sv =
        Eigen::JacobiSVD<Eigen::MatrixXd>(Eigen::MatrixXd(d.J)).singularValues();
    const double ref = sv[0] / sv[2];
    EXPECT_NEAR(kappa, ref, 1e-12 * ref);
    EXPECT_NEAR(d.detA, d.A.determinant(), 1e-14);
    EXPECT_LT(test::rel_err(Eigen::Matrix3d(d.Ainv * d.A), Eigen::Matrix3d::Identity(), 1.0),
              1e-13);
  }
}

TEST(Jacobian, IsotropicAgileEyeHasUnitCondition) {
  // The Agile Eye: alpha1 = alpha2 = 90 deg with mutually orthogonal u_i
  // (beta = acos(1/sqrt(3))) and gamma = beta is isotropic at its home pose, kappa = 1.
  DesignParams p;
  p.beta = std::acos(1 / std::sqrt(3.0));
  p.gamma = std::acos(1 / std::sqrt(3.0));
  const Model model(p);
  // Home pose Rp = Rz(pi/3): v_i = -u_{i+2}, so each leg's roots are w_i = +-u_{i+1} and
  // (u_i, w_i, v_i) is orthonormal, whatever the modes.
  Data d(model);
  ASSERT_EQ(inverse_kinematics(model, d, test::expmap(Eigen::Vector3d(0, 0, std::numbers::pi / 3))),
            KinStatus::Ok);
  jacobian(model, d);
  const double best = condition_number(model, d);
  EXPECT_NEAR(d.serial_measure.minCoeff(), 1.0, 1e-12);
  EXPECT_NEAR(best, 1.0, 1e-12);
}

TEST(Rates, PassiveRatesDecomposeOmegaAndMatchFiniteDifferences) {
  std::mt19937_64 rng(25);
  const HarmonicTrajectory traj = HarmonicTrajectory::paper();
  int checked = 0;
  for (int n = 0; n < 30; ++n) {
    const Model model(test::random_design(rng));
    Data d(model), d1(model), d2(model);
    const double t = test::uniform(rng, 0.5, 6.0), h = 1e-4;
    auto at = [&](double tt, Data& out) {
      Eigen::Vector3d x, xd, xdd;
      traj.evaluate(tt, x, xd, xdd);
      const PoseSample s = make_pose_sample(tt, x, xd, xdd);
      if (inverse_kinematics(model, out, s.Rp) != KinStatus::Ok) return false;
      jacobian(model, out);
      rates(model, out, s.omega, s.omegadot);
      return true;
    };
    if (!at(t, d) || !at(t + h, d1) || !at(t - h, d2)) continue;
    if (d.serial_measure.minCoeff() < 0.1 || d.parallel_measure < 0.1) continue;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d sum =
          d.thetadot[i] * model.u[i] + d.phi2dot[i] * d.w[i] + d.phi3dot[i] * d.v[i];
      EXPECT_LT((sum - d.omega).norm(), 1e-13 * std::max(1.0, d.omega.norm()));
      // Central differences in time, O(h^2) ~ 1e-8 of the second derivative.
      const double fd_theta =
          std::remainder(d1.theta[i] - d2.theta[i], 2 * std::numbers::pi) / (2 * h);
      EXPECT_NEAR(d.thetadot[i], fd_theta, 1e-7 * std::max(1.0, std::abs(fd_theta)));
      EXPECT_NEAR(d.thetaddot[i], (d1.thetadot[i] - d2.thetadot[i]) / (2 * h), 1e-6);
      EXPECT_NEAR(d.phi2ddot[i], (d1.phi2dot[i] - d2.phi2dot[i]) / (2 * h), 1e-6);
      EXPECT_NEAR(d.phi3ddot[i], (d1.phi3dot[i] - d2.phi3dot[i]) / (2 * h), 1e-6);
      // w turns with the proximal link: wdot = thetadot u x w.
      const Eigen::Vector3d wdot_fd = (d1.w[i] - d2.w[i]) / (2 * h);
      EXPECT_LT((wdot_fd - d.thetadot[i] * d.uxw[i]).norm(), 1e-7);
    }
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

}  // namespace
}  // namespace spm
