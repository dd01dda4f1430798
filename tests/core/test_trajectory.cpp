// Trajectories: harmonic derivatives, the not-a-knot spline, time grids, pose samples.
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "spm/euler.hpp"
#include "spm/trajectory.hpp"

namespace spm {
namespace {

TEST(Trajectory, HarmonicDerivativesMatchFiniteDifferences) {
  using Fn = HarmonicTerm::Fn;
  const HarmonicTrajectory traj(
      {HarmonicAngle{0.3, {{Fn::Sin, 0.5, 1.3, 0.2}, {Fn::Cos, -0.2, 3.1, -1.0}}},
       HarmonicAngle{-0.1, {{Fn::Cos, 0.4, 0.7, 2.0}}}, HarmonicAngle{0.0, {}}});
  for (double t : {0.0, 0.7, 2.3, 5.9}) {
    Eigen::Vector3d x, xd, xdd, xp, xdp, xddp, xm, xdm, xddm;
    traj.evaluate(t, x, xd, xdd);
    const double h = 1e-5;  // central differences: O(h^2) ~ 1e-10 of the third derivative
    traj.evaluate(t + h, xp, xdp, xddp);
    traj.evaluate(t - h, xm, xdm, xddm);
    EXPECT_LT((xd - (xp - xm) / (2 * h)).norm(), 1e-8);
    EXPECT_LT((xdd - (xdp - xdm) / (2 * h)).norm(), 1e-8);
    EXPECT_NEAR(x[0], 0.3 + 0.5 * std::sin(1.3 * t + 0.2) - 0.2 * std::cos(3.1 * t - 1.0), 1e-15);
    EXPECT_EQ(x[2], 0.0);
  }
}

TEST(Trajectory, PaperTrajectoryReadsPhasesAsRadians) {
  Eigen::Vector3d x, xd, xdd;
  HarmonicTrajectory::paper().evaluate(1.0, x, xd, xdd);
  EXPECT_NEAR(x[0], 0.56 * std::sin(1.2 - 59.9), 1e-15);
  EXPECT_NEAR(x[1], -0.4 * std::cos(0.4 - 20.0), 1e-15);
  EXPECT_NEAR(x[2], -0.36 * std::sin(0.6 - 30.0), 1e-15);
}

TEST(Trajectory, RejectsNonFiniteHarmonicNumbersByName) {
  using Fn = HarmonicTerm::Fn;
  try {
    HarmonicTrajectory({HarmonicAngle{0, {}}, HarmonicAngle{0, {{Fn::Sin, 1, NAN, 0}}},
                        HarmonicAngle{INFINITY, {}}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("phi.terms[0].omega"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("delta.offset"), std::string::npos) << e.what();
  }
}

TEST(Trajectory, NotAKnotSplineReproducesCubicsExactly) {
  // A not-a-knot spline reproduces any cubic, with its derivatives, on uneven knots.
  auto f = [](double t) { return 0.3 - 1.2 * t + 0.7 * t * t - 0.25 * t * t * t; };
  auto df = [](double t) { return -1.2 + 1.4 * t - 0.75 * t * t; };
  auto ddf = [](double t) { return 1.4 - 1.5 * t; };
  std::vector<double> t{0.0, 0.4, 0.5, 1.3, 2.0, 2.2, 3.5}, y;
  for (double tt : t) y.push_back(f(tt));
  const CubicSpline s(t, y);
  for (double tt = 0; tt <= 3.5; tt += 0.05) {
    double v, dv, ddv;
    s.evaluate(tt, v, dv, ddv);
    EXPECT_NEAR(v, f(tt), 1e-12);
    EXPECT_NEAR(dv, df(tt), 1e-11);
    EXPECT_NEAR(ddv, ddf(tt), 1e-10);
  }
  // Four points: the single cubic through them.
  std::vector<double> t4{0, 1, 2.5, 3}, y4;
  for (double tt : t4) y4.push_back(f(tt));
  const CubicSpline s4(t4, y4);
  double v, dv, ddv;
  s4.evaluate(1.7, v, dv, ddv);
  EXPECT_NEAR(v, f(1.7), 1e-12);
  EXPECT_NEAR(ddv, ddf(1.7), 1e-11);
  // Three points: a parabola; two: a line.
  const CubicSpline s3({0, 1, 3}, {1, 2, 10});  // y = 1 + t^2 through (0,1), (1,2), (3,10)
  s3.evaluate(2.0, v, dv, ddv);
  EXPECT_NEAR(v, 5, 1e-13);
  EXPECT_NEAR(dv, 4, 1e-13);
  EXPECT_NEAR(ddv, 2, 1e-13);
  const CubicSpline s2({0, 2}, {1, 5});
  s2.evaluate(0.5, v, dv, ddv);
  EXPECT_NEAR(v, 2, 1e-15);
  EXPECT_NEAR(dv, 2, 1e-15);
  EXPECT_EQ(ddv, 0);
}

TEST(Trajectory, SplineOfSampledHarmonicConverges) {
  // Sampling the paper trajectory at 0.01 s and splining it: O(h^4) error in the angles.
  const HarmonicTrajectory ref = HarmonicTrajectory::paper();
  std::vector<double> t;
  std::array<std::vector<double>, 3> x;
  for (int k = 0; k <= 650; ++k) {
    Eigen::Vector3d a, b, c;
    ref.evaluate(k * 0.01, a, b, c);
    t.push_back(k * 0.01);
    for (int j = 0; j < 3; ++j) x[j].push_back(a[j]);
  }
  const SplineTrajectory s(t, x);
  for (double tt = 0.003; tt < 6.5; tt += 0.137) {
    Eigen::Vector3d a, b, c, a2, b2, c2;
    ref.evaluate(tt, a, b, c);
    s.evaluate(tt, a2, b2, c2);
    EXPECT_LT((a - a2).norm(), 1e-9);
    EXPECT_LT((b - b2).norm(), 1e-6);
    EXPECT_LT((c - c2).norm(), 1e-3);
  }
}

TEST(Trajectory, SplineRejectsBadSamples) {
  EXPECT_THROW(SplineTrajectory({0.0}, {std::vector<double>{0}, {0}, {0}}), std::invalid_argument);
  try {
    SplineTrajectory({0.0, 1.0, 1.0}, {std::vector<double>{0, 0, 0}, {0, NAN, 0}, {0, 0, 0}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("sample 2: t = 1 is not greater"), std::string::npos) << m;
    EXPECT_NE(m.find("sample 1: phi = nan"), std::string::npos) << m;
  }
}

TEST(Trajectory, TimeGridCountsThePaperSamples) {
  const TimeGrid g{0.0, 6.5, 0.01};
  EXPECT_TRUE(g.validate().empty());
  EXPECT_EQ(g.size(), 651u);
  EXPECT_DOUBLE_EQ(g.time(650), 6.5);
  EXPECT_EQ((TimeGrid{0.0, 1.0, 0.3}).size(), 4u);  // 0, 0.3, 0.6, 0.9
  EXPECT_EQ((TimeGrid{2.0, 2.0, 0.1}).size(), 1u);
  EXPECT_FALSE((TimeGrid{0, 1, 0}).validate().empty());
  EXPECT_FALSE((TimeGrid{1, 0, 0.1}).validate().empty());
  EXPECT_FALSE((TimeGrid{0, 1e9, 1e-3}).validate().empty());
  // A spline's domain is its samples' span.
  const SplineTrajectory s({0.0, 1.0}, {std::vector<double>{0, 1}, {0.2, 0.2}, {0, 0}});
  EXPECT_THROW(sample(s, TimeGrid{0, 1.5, 0.1}), std::invalid_argument);
  EXPECT_EQ(sample(s, TimeGrid{0, 1.0, 0.1}).size(), 11u);
}

TEST(Trajectory, PoseSampleAngularVelocityMatchesRotationDerivative) {
  // omega from G_T xdot against vee(Rdot Rp^T) by central differences; omegadot likewise.
  const HarmonicTrajectory traj = HarmonicTrajectory::paper();
  for (double t : {0.3, 2.0, 4.4}) {
    auto pose = [&](double tt) {
      Eigen::Vector3d x, xd, xdd;
      traj.evaluate(tt, x, xd, xdd);
      return make_pose_sample(tt, x, xd, xdd);
    };
    const double h = 1e-5;
    const PoseSample s = pose(t), sp = pose(t + h), sm = pose(t - h);
    const Eigen::Matrix3d W = (sp.Rp - sm.Rp) / (2 * h) * s.Rp.transpose();
    EXPECT_LT((Eigen::Vector3d(W(2, 1), W(0, 2), W(1, 0)) - s.omega).norm(), 1e-9);
    EXPECT_LT(((sp.omega - sm.omega) / (2 * h) - s.omegadot).norm(), 1e-9);
    EXPECT_LT((s.Rp.transpose() * s.Rp - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  }
}

}  // namespace
}  // namespace spm
