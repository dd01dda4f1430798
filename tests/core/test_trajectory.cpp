// Trajectories: harmonic derivatives, the not-a-knot spline, time grids, pose samples, and
// unit-quaternion trajectories (interpolation on the sphere, rates, the upright pose).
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
  // A step larger than the span (one sample) and fewer than 3 samples are not a path.
  EXPECT_FALSE((TimeGrid{2.0, 2.0, 0.1}).validate().empty());
  EXPECT_NE((TimeGrid{0, 2, 5}).validate().at(0).message.find("larger than the span"),
            std::string::npos);
  EXPECT_NE((TimeGrid{0, 0.015, 0.01}).validate().at(0).message.find("gives 2 samples"),
            std::string::npos);
  EXPECT_TRUE((TimeGrid{0, 0.02, 0.01}).validate().empty());  // 3 samples
  EXPECT_THROW(sample(HarmonicTrajectory::paper(), TimeGrid{0, 2, 5}), std::invalid_argument);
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

// ---- unit quaternions --------------------------------------------------------------------

/// (qw, qx, qy, qz) of a rotation.
Eigen::Vector4d quat_of(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return {q.w(), q.x(), q.y(), q.z()};
}

/// Samples of the rotation expmap(r(t)) at `times`, every other one with its sign flipped
/// (q and -q are the same rotation: the trajectory must align them).
template <class F>
QuaternionTrajectory quaternion_samples(const std::vector<double>& times, F r) {
  std::array<std::vector<double>, 4> q;
  for (std::size_t k = 0; k < times.size(); ++k) {
    const Eigen::Vector4d v = quat_of(test::expmap(r(times[k]))) * (k % 2 ? -1.0 : 1.0);
    for (int c = 0; c < 4; ++c) q[c].push_back(v[c]);
  }
  return QuaternionTrajectory(times, q);
}

/// Knots from -2 to 2 s, about 0.05 s apart and uneven, with t = 0 among them.
std::vector<double> uneven_times() {
  std::vector<double> t;
  for (int k = -40; k <= 40; ++k) t.push_back(0.05 * k + 0.012 * std::sin(3.7 * k));
  return t;
}

Eigen::Vector3d vee(const Eigen::Matrix3d& W) { return {W(2, 1), W(0, 2), W(1, 0)}; }

// Through the home pose at t = 0 (r(0) = 0, moving), and resting there (r(0) = r'(0) = 0).
Eigen::Vector3d through_home(double t) {
  return {0.5 * std::sin(1.3 * t), -0.3 * std::sin(0.9 * t), 0.8 * std::sin(0.5 * t)};
}
Eigen::Vector3d rest_at_home(double t) {
  return (1 - std::cos(1.1 * t)) * Eigen::Vector3d(0.4, -0.3, 0.7);
}

TEST(QuaternionTrajectory, PassesThroughEverySampleOnTheSphere) {
  const std::vector<double> times = uneven_times();
  const QuaternionTrajectory traj = quaternion_samples(times, through_home);
  for (double t : times) {
    // At a knot the spline returns its sample up to rounding: R(q_k) to a few ulps.
    const Eigen::Matrix3d R = test::expmap(through_home(t));
    EXPECT_LT((traj.pose(t).Rp - R).cwiseAbs().maxCoeff(), 1e-14) << t;
  }
  for (double t = -2; t <= 2; t += 0.0137) {
    Eigen::Vector4d q, qd, qdd;
    traj.evaluate_quaternion(t, q, qd, qdd);
    // On the sphere: |q| = 1, q.qdot = 0 and q.qddot + |qdot|^2 = 0 (derivatives of |q|^2),
    // to rounding (1e-15 of numbers of order 1).
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_NEAR(q.dot(qd), 0.0, 1e-14 * (1 + qd.norm()));
    EXPECT_NEAR(q.dot(qdd) + qd.squaredNorm(), 0.0, 1e-13 * (1 + qdd.norm()));
    const PoseSample s = traj.pose(t);
    EXPECT_LT((s.Rp.transpose() * s.Rp - Eigen::Matrix3d::Identity()).norm(), 1e-15);
    EXPECT_NEAR(s.Rp.determinant(), 1.0, 1e-15);
  }
}

TEST(QuaternionTrajectory, AngularRatesMatchFiniteDifferencesThroughTheHomePose) {
  // omega against vee((Rp(t+h) - Rp(t-h))/(2h) Rp^T) and omegadot against central differences
  // of omega. h = 1e-5: truncation O(h^2) ~ 1e-10 and rounding ~ 1e-16/h ~ 1e-11, so 1e-8.
  // At a knot (t = 0, the home pose) the spline's third derivative jumps, which adds
  // h/4 times that jump (~ knot spacing * 4th derivative ~ 1e-1) to the difference of omega:
  // 1e-6 there.
  const double h = 1e-5;
  for (auto* r : {&through_home, &rest_at_home}) {
    const QuaternionTrajectory traj = quaternion_samples(uneven_times(), r);
    for (double t : {-1.337, -0.4, 0.0, 0.013, 0.61, 1.9}) {
      const PoseSample s = traj.pose(t), sp = traj.pose(t + h), sm = traj.pose(t - h);
      const Eigen::Vector3d w_fd = vee((sp.Rp - sm.Rp) / (2 * h) * s.Rp.transpose());
      EXPECT_LT((w_fd - s.omega).norm(), 1e-8) << t;
      const double tol = t == 0.0 ? 1e-6 : 1e-8;
      EXPECT_LT(((sp.omega - sm.omega) / (2 * h) - s.omegadot).norm(), tol) << t;
      EXPECT_TRUE(s.x.allFinite() && s.xdot.allFinite() && s.xddot.allFinite() &&
                  s.accel.allFinite());
    }
    const PoseSample home = traj.pose(0.0);
    EXPECT_LT((home.Rp - Eigen::Matrix3d::Identity()).norm(), 1e-15);
    EXPECT_EQ(home.sin_phi, 0.0);  // upright: the Euler rates are undefined, not NaN
    EXPECT_EQ(home.xdot, Eigen::Vector3d::Zero());
    EXPECT_EQ(home.accel, Eigen::Vector3d::Zero());
    // The exact rates there: omega = r'(0) for r(0) = 0 (0 at rest), to the spline's error.
    const Eigen::Vector3d w0 =
        r == &through_home ? Eigen::Vector3d(0.65, -0.27, 0.4) : Eigen::Vector3d::Zero();
    EXPECT_LT((home.omega - w0).norm(), 1e-5);
  }
}

TEST(QuaternionTrajectory, RestingUprightGivesZeroRatesAndFiniteAngles) {
  // Every sample the identity: the splines are constants, so q = 1 and every rate is exactly 0.
  const std::vector<double> t{0, 0.5, 1, 2};
  const std::vector<double> one(4, 1.0), zero(4, 0.0);
  const QuaternionTrajectory traj(t, {one, zero, zero, zero});
  for (const PoseSample& s : sample(traj, TimeGrid{0, 2, 0.1})) {
    EXPECT_EQ(s.Rp, Eigen::Matrix3d::Identity());
    EXPECT_EQ(s.omega, Eigen::Vector3d::Zero());
    EXPECT_EQ(s.omegadot, Eigen::Vector3d::Zero());
    EXPECT_EQ(s.x, Eigen::Vector3d::Zero());
    EXPECT_EQ(s.sin_phi, 0.0);
    EXPECT_TRUE(s.xdot.allFinite() && s.xddot.allFinite() && s.accel.allFinite());
  }
}

TEST(QuaternionTrajectory, ReproducesTheSampledPaperTrajectory) {
  // The paper's Euler trajectory sampled every 0.01 s as quaternions: the not-a-knot spline's
  // errors are O(h^4) in q, O(h^3) in qdot and O(h^2) in qddot with h = 0.01 and derivatives
  // of order 1, larger in the end intervals: Rp 1e-9, omega 1e-6, omegadot 1e-3 (the bounds
  // of the Euler spline's test above).
  const HarmonicTrajectory ref = HarmonicTrajectory::paper();
  std::vector<double> t;
  std::array<std::vector<double>, 4> q;
  for (int k = 0; k <= 650; ++k) {
    t.push_back(k * 0.01);
    const Eigen::Vector4d v = quat_of(ref.pose(t.back()).Rp);
    for (int c = 0; c < 4; ++c) q[c].push_back(v[c]);
  }
  const QuaternionTrajectory traj(t, q);
  for (double tt = 0.003; tt < 6.5; tt += 0.137) {
    const PoseSample a = ref.pose(tt), b = traj.pose(tt);
    EXPECT_LT((a.Rp - b.Rp).cwiseAbs().maxCoeff(), 1e-9) << tt;
    EXPECT_LT((a.omega - b.omega).norm(), 1e-6) << tt;
    EXPECT_LT((a.omegadot - b.omegadot).norm(), 1e-3) << tt;
    // The paper's phi < 0: the quaternion's angles are the other ZXZ solution
    // (psi + pi, -phi, delta + pi), the same rotation, the same acceleration share G_T xddot.
    EXPECT_NEAR(b.x[1], -a.x[1], 1e-9);
    EXPECT_NEAR(b.sin_phi, -a.sin_phi, 1e-9);
    EXPECT_LT((a.accel - b.accel).norm(), 1e-3) << tt;
    EXPECT_LT((rotation_zxz(b.x[0], b.x[1], b.x[2]) - b.Rp).cwiseAbs().maxCoeff(), 1e-14);
  }
}

TEST(QuaternionTrajectory, EulerAnglesOfTheSamplesAreContinuous) {
  // sample() unwraps psi and delta. Tilted by 0.3 rad about a horizontal axis that turns twice
  // around z (psi = pi t, delta = -pi t, which wrap at +-pi), then upright spinning about z
  // (only psi + delta defined: psi is kept, delta carries the spin).
  std::vector<double> times;
  std::array<std::vector<double>, 4> q;
  auto add = [&](double t, const Eigen::Matrix3d& R) {
    times.push_back(t);
    const Eigen::Vector4d v = quat_of(R);
    for (int c = 0; c < 4; ++c) q[c].push_back(v[c]);
  };
  const double pi = std::numbers::pi;
  for (int k = 0; k <= 40; ++k)
    add(0.1 * k,
        test::expmap(0.3 * Eigen::Vector3d(std::cos(pi * 0.1 * k), std::sin(pi * 0.1 * k), 0)));
  const QuaternionTrajectory tilted(times, q);
  const auto s = sample(tilted, TimeGrid{0, 4, 0.01});
  for (std::size_t k = 1; k < s.size(); ++k) {
    // 0.01 s steps of rates of pi rad/s: a step over 0.1 rad would be a wrap.
    EXPECT_LT(std::abs(s[k].x[0] - s[k - 1].x[0]), 0.1) << s[k].t;
    EXPECT_LT(std::abs(s[k].x[2] - s[k - 1].x[2]), 0.1) << s[k].t;
    // The unwrapped angles still describe Rp, to the spline's error of the tilt.
    EXPECT_LT((rotation_zxz(s[k].x[0], s[k].x[1], s[k].x[2]) - s[k].Rp).cwiseAbs().maxCoeff(),
              1e-14);
    // The tilt is the splined quaternion's, not exact between knots: a cubic spline's error
    // 5/384 h^4 |q| ~ 2e-5 per component (h = 0.1 s, q = 0.15 pi^4), about twice that
    // in the angle; 8e-5 at most is measured. 2e-4 is this bound's order with margin.
    EXPECT_NEAR(s[k].x[1], 0.3, 2e-4);
  }
  EXPECT_NEAR(s.back().x[0] - s.front().x[0], 4 * pi, 1e-5);  // two turns, unwrapped
  EXPECT_NEAR(s.back().x[2] - s.front().x[2], -4 * pi, 1e-5);

  times.clear();
  for (auto& c : q) c.clear();
  for (int k = 0; k <= 80; ++k) add(0.1 * k, test::expmap(Eigen::Vector3d(0, 0, 1.5 * 0.1 * k)));
  const QuaternionTrajectory spin(times, q);
  const auto u = sample(spin, TimeGrid{0, 8, 0.01});
  for (std::size_t k = 0; k < u.size(); ++k) {
    EXPECT_EQ(u[k].sin_phi, 0.0);
    EXPECT_EQ(u[k].x[0], u[0].x[0]);  // psi kept
    // psi + delta = the spin angle 1.5 t (12 rad at the end: unwrapped), to the spline's error.
    EXPECT_NEAR(u[k].x[0] + u[k].x[2], 1.5 * u[k].t, 1e-6) << u[k].t;
    EXPECT_EQ(u[k].xdot, Eigen::Vector3d::Zero());
    EXPECT_NEAR(u[k].omega[2], 1.5, 1e-4);
  }
}

TEST(QuaternionTrajectory, RefusesBadSamplesNamingTheIndex) {
  auto error_of = [](std::vector<double> t, std::array<std::vector<double>, 4> q) {
    try {
      QuaternionTrajectory traj(std::move(t), std::move(q));
    } catch (const TrajectorySampleError& e) {
      return std::to_string(e.sample()) + ": " + e.message();
    }
    return std::string("no error");
  };
  const std::vector<double> one(3, 1.0), zero(3, 0.0);
  EXPECT_NE(error_of({0, 1}, {std::vector<double>{1, 1}, {0, 0}, {0, 0}, {0, 0}})
                .find("need at least 3 samples, got 2"),
            std::string::npos);
  EXPECT_NE(error_of({0, 1, NAN}, {one, zero, zero, zero}).find("2: t = nan is not finite"),
            std::string::npos);
  EXPECT_NE(error_of({0, 1, 1}, {one, zero, zero, zero}).find("2: t = 1 is not greater"),
            std::string::npos);
  EXPECT_NE(error_of({0, 1, 2}, {one, {0, INFINITY, 0}, zero, zero}).find("1: qx = inf"),
            std::string::npos);
  EXPECT_NE(error_of({0, 1, 2}, {std::vector<double>{1, 1.01, 1}, zero, zero, zero})
                .find("1: |q| = 1.01 differs from 1 by more than 0.001"),
            std::string::npos);
  // Within 1e-3 of 1: normalized.
  EXPECT_EQ(error_of({0, 1, 2}, {std::vector<double>{1, 1.0009, 1}, zero, zero, zero}), "no error");
  // 120 deg about z between samples 1 and 2: cos(60 deg) = 0.5.
  const double c = std::cos(std::numbers::pi / 3), s = std::sin(std::numbers::pi / 3);
  EXPECT_NE(error_of({0, 1, 2}, {std::vector<double>{1, 1, c}, zero, zero, {0, 0, s}})
                .find("2: the rotation from the previous sample is 120 deg, more than 90 deg"),
            std::string::npos);
  // -q is q: 120 deg the short way round is 240 deg the other: still refused, never flipped.
  EXPECT_NE(error_of({0, 1, 2}, {std::vector<double>{1, 1, -c}, zero, zero, {0, 0, -s}})
                .find("is 120 deg"),
            std::string::npos);
  // Exactly 90 deg is allowed.
  const double h = std::sqrt(0.5);
  EXPECT_EQ(error_of({0, 1, 2}, {std::vector<double>{1, h, 0}, zero, zero, {0, h, 1}}), "no error");
  // Very uneven spacing, 90 deg steps: the spline strays far from the unit sphere.
  const std::vector<double> tt{0, 1, 1.001, 1.002, 2};
  EXPECT_NE(error_of(tt, {std::vector<double>{1, h, 0, -h, -1}, std::vector<double>(5, 0.0),
                          std::vector<double>(5, 0.0), std::vector<double>{0, h, 1, h, 0}})
                .find("too unevenly spaced"),
            std::string::npos);
}

TEST(QuaternionTrajectory, ZxzAnglesOfRotations) {
  std::mt19937_64 rng(7);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d x(test::uniform(rng, -3, 3), test::uniform(rng, 0.01, 3.13),
                            test::uniform(rng, -3, 3));
    const Eigen::Matrix3d R = rotation_zxz(x[0], x[1], x[2]);
    const Eigen::Vector3d y = zxz_angles(R);
    EXPECT_LT((rotation_zxz(y[0], y[1], y[2]) - R).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_NEAR(y[1], x[1], 1e-13);
    EXPECT_LT((quaternion_rotation(quat_of(R)) - R).cwiseAbs().maxCoeff(), 1e-15);
  }
  // Upright: psi carries psi + delta (phi = 0) or psi - delta (phi = pi).
  const Eigen::Vector3d up = zxz_angles(rotation_zxz(0.4, 0.0, 0.3));
  EXPECT_NEAR(up[0], 0.7, 1e-15);
  EXPECT_EQ(up[2], 0.0);
  const Eigen::Vector3d down = zxz_angles(rotation_zxz(0.4, std::numbers::pi, 0.3));
  EXPECT_LT((rotation_zxz(down[0], down[1], down[2]) - rotation_zxz(0.4, std::numbers::pi, 0.3))
                .cwiseAbs()
                .maxCoeff(),
            1e-15);
}

TEST(QuaternionTrajectory, EulerTrajectoriesSampleExactlyAsBefore) {
  // The default pose() is make_pose_sample of evaluate(): bit for bit, no unwrapping.
  const HarmonicTrajectory traj = HarmonicTrajectory::paper();
  const auto s = sample(traj, TimeGrid{0, 6.5, 0.5});
  for (const PoseSample& p : s) {
    Eigen::Vector3d x, xd, xdd;
    traj.evaluate(p.t, x, xd, xdd);
    const PoseSample q = make_pose_sample(p.t, x, xd, xdd);
    EXPECT_EQ(p.x, q.x);
    EXPECT_EQ(p.Rp, q.Rp);
    EXPECT_EQ(p.omega, q.omega);
    EXPECT_EQ(p.omegadot, q.omegadot);
    EXPECT_EQ(p.accel, q.accel);
    EXPECT_EQ(p.sin_phi, q.sin_phi);
  }
}

}  // namespace
}  // namespace spm
