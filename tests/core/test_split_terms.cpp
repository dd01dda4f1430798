// The paper's torque split (docs/CONVENTIONS.md section 5, eq. 15): tau_acc, tau_vel and tau_grav
// each have their own formula in dynamics_split (none is what is left of tau), so their sum against
// inverse_dynamics' total is a real check, here on random designs, poses and rates, at rest,
// without acceleration, and with the design duals of the gradient code.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <utility>

#include "../test_util.hpp"
#include "spm/ad.hpp"
#include "spm/dynamics.hpp"

namespace spm {
namespace {

// tau and the three terms are four projections of per-body moments through the same B A^-T,
// each rounded on its own: a few tens of operations of relative error eps = 2.2e-16 on moments
// of the terms' size, amplified by at most the conditioning of B A^-T (bounded here by the
// poses' margins >= 0.1). Measured worst 1.4e-15 of the terms' size (the sum of their max
// norms, not of tau, which can be much smaller where they cancel); 1e-12 leaves three decades
// for less benign designs and still sees any dropped, doubled or misplaced term (those are
// O(1) of it).
constexpr double kSumRel = 1e-12;

/// |tau_acc + tau_vel + tau_grav - tau|_inf relative to the terms' size.
double sum_error(const Data& d) {
  const double scale = d.tau_acc.cwiseAbs().maxCoeff() + d.tau_vel.cwiseAbs().maxCoeff() +
                       d.tau_grav.cwiseAbs().maxCoeff();
  return (d.tau_acc + d.tau_vel + d.tau_grav - d.tau).cwiseAbs().maxCoeff() /
         std::max(scale, 1e-300);
}

TEST(SplitTerms, SumToTheTotalTorqueOnRandomDesignsPosesAndRates) {
  std::mt19937_64 rng(71);
  double worst = 0;
  for (int n = 0; n < 200; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    const Eigen::Vector3d& x = c.x;
    const Model& model = c.model;
    // Rates from slow to fast, so that each term in turn dominates.
    const double v = std::pow(10.0, test::uniform(rng, -2, 1.5));
    const double a = std::pow(10.0, test::uniform(rng, -2, 2));
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * v, xdd = Eigen::Vector3d::Random() * a;
    test::FullSample f(model);
    ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, xdd));
    ASSERT_TRUE(f.d.tau.allFinite() && f.d.tau_vel.allFinite());
    const double e = sum_error(f.d);
    worst = std::max(worst, e);
    EXPECT_LT(e, kSumRel) << "tau " << f.d.tau.transpose() << " acc " << f.d.tau_acc.transpose()
                          << " vel " << f.d.tau_vel.transpose() << " grav "
                          << f.d.tau_grav.transpose();
  }
  std::cout << "worst |acc + vel + grav - tau| / |terms|: " << worst << "\n";
}

TEST(SplitTerms, RestingPoseHasNoVelocityTerm) {
  // xdot = 0: omega = 0 and omegadot = accel exactly, so every velocity product and the
  // rates' share of omegadot are exact zeros and tau_vel is 0 to the bit.
  std::mt19937_64 rng(72);
  for (int n = 0; n < 50; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    const Eigen::Vector3d& x = c.x;
    const Model& model = c.model;
    const Eigen::Vector3d xdd = Eigen::Vector3d::Random() * 5;
    test::FullSample f(model);
    ASSERT_TRUE(test::evaluate_full(model, f, 0, x, Eigen::Vector3d::Zero(), xdd));
    EXPECT_EQ(f.d.tau_vel, Eigen::Vector3d::Zero()) << f.d.tau_vel.transpose();
    EXPECT_LT(sum_error(f.d), kSumRel);
    // At rest without acceleration both the total and tau_grav project the gravity moments
    // alone, and the acceleration term is an exact zero.
    ASSERT_TRUE(
        test::evaluate_full(model, f, 0, x, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
    EXPECT_EQ(f.d.tau_acc, Eigen::Vector3d::Zero());
    EXPECT_EQ(f.d.tau_vel, Eigen::Vector3d::Zero());
    EXPECT_EQ(f.d.tau_grav, f.d.tau);
  }
}

TEST(SplitTerms, MotionWithoutAccelerationHasNoAccelerationTerm) {
  // xddot = 0: accel = 0 exactly, tau_acc is an exact zero and the velocity and gravity terms
  // carry the whole torque (omegadot = Gdot_T xdot is not zero: that is part of tau_vel).
  std::mt19937_64 rng(73);
  double worst = 0;
  for (int n = 0; n < 50; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    const Eigen::Vector3d& x = c.x;
    const Model& model = c.model;
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * 3;
    test::FullSample f(model);
    ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, Eigen::Vector3d::Zero()));
    EXPECT_EQ(f.d.tau_acc, Eigen::Vector3d::Zero());
    EXPECT_GT(f.d.tau_vel.norm(), 0);
    const double e = sum_error(f.d);
    worst = std::max(worst, e);
    EXPECT_LT(e, kSumRel);
  }
  std::cout << "worst sum error without acceleration: " << worst << "\n";
}

TEST(SplitTerms, EachTermHasItsOwnDependenceOnTheRates) {
  // tau_grav depends on the pose only, tau_acc on xddot only (linearly), tau_vel on xdot only
  // (quadratically). Doubling is exact in binary: tau_acc(2 xddot) = 2 tau_acc(xddot) to the
  // bit; tau_vel(2 xdot) = 4 tau_vel(xdot) to rounding.
  std::mt19937_64 rng(74);
  for (int n = 0; n < 50; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    const Eigen::Vector3d& x = c.x;
    const Model& model = c.model;
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * 2, xdd = Eigen::Vector3d::Random() * 5;
    test::FullSample f(model), g(model);
    ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, xdd));
    // tau_vel's rounding is on the scale of all terms: omegadot - accel, the rates' share of
    // omegadot, is rounded on the scale of accel.
    const double scale = f.d.tau_acc.cwiseAbs().maxCoeff() + f.d.tau_vel.cwiseAbs().maxCoeff() +
                         f.d.tau_grav.cwiseAbs().maxCoeff();
    ASSERT_TRUE(test::evaluate_full(model, g, 0, x, 2 * xd, xdd));
    EXPECT_EQ(g.d.tau_acc, f.d.tau_acc);
    EXPECT_EQ(g.d.tau_grav, f.d.tau_grav);
    EXPECT_LT((g.d.tau_vel - 4 * f.d.tau_vel).cwiseAbs().maxCoeff(), kSumRel * 4 * scale);
    ASSERT_TRUE(test::evaluate_full(model, g, 0, x, xd, 2 * xdd));
    EXPECT_EQ(g.d.tau_acc, Eigen::Vector3d(2 * f.d.tau_acc));
    EXPECT_EQ(g.d.tau_grav, f.d.tau_grav);
    EXPECT_LT((g.d.tau_vel - f.d.tau_vel).cwiseAbs().maxCoeff(), kSumRel * scale);
  }
}

TEST(SplitTerms, DesignDualsGiveTheSameValuesAndASummingDerivative) {
  // The gradient code runs dynamics_split on design duals: their values are the double path's,
  // the derivatives of the terms sum to that of tau and, at rest, tau_vel's are exact zeros.
  using D = ad::Dual<double, 3>;
  using V3 = Eigen::Matrix<D, 3, 1>;
  std::mt19937_64 rng(75);
  double worst = 0, worst_value = 0;
  for (int n = 0; n < 30; ++n) {
    const test::RegularCase c = test::random_regular_case(rng);
    const DesignParams& p = c.p;
    const Eigen::Vector3d& x = c.x;
    const Model& model = c.model;
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * 2, xdd = Eigen::Vector3d::Random() * 5;
    for (const bool rest : {false, true}) {
      const Eigen::Vector3d xdn = rest ? Eigen::Vector3d::Zero() : xd;
      test::FullSample f(model);
      ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xdn, xdd));
      DesignParamsTpl<D> q = p.cast<D>();
      q.alpha2 = D::variable(p.alpha2, 0);
      q.radius = D::variable(p.radius, 1);
      q.rhoP = D::variable(p.rhoP, 2);
      const ModelTpl<D> mq(q, true);
      DataTpl<D> d(mq);
      ASSERT_EQ(inverse_kinematics_axes(mq, d, f.s.Rp.cast<D>()), KinStatus::Ok);
      jacobian(mq, d);
      rates(mq, d, f.s.omega.cast<D>(), f.s.omegadot.cast<D>());
      inverse_dynamics(mq, d);
      dynamics_split(mq, d, f.s.accel.cast<D>());
      // The values: the same formulas as the double path (Eigen orders the double sums its own
      // way, so to rounding, not to the bit).
      const double vscale = f.d.tau_acc.cwiseAbs().maxCoeff() + f.d.tau_vel.cwiseAbs().maxCoeff() +
                            f.d.tau_grav.cwiseAbs().maxCoeff();
      for (int i = 0; i < 3; ++i)
        for (const auto& [dual, real] :
             {std::pair{d.tau[i].v, f.d.tau[i]}, std::pair{d.tau_acc[i].v, f.d.tau_acc[i]},
              std::pair{d.tau_vel[i].v, f.d.tau_vel[i]},
              std::pair{d.tau_grav[i].v, f.d.tau_grav[i]}}) {
          worst_value = std::max(worst_value, std::abs(dual - real) / vscale);
          EXPECT_NEAR(dual, real, kSumRel * vscale);
        }
      if (rest) {
        EXPECT_EQ(Eigen::Vector3d(d.tau_vel[0].v, d.tau_vel[1].v, d.tau_vel[2].v),
                  Eigen::Vector3d::Zero());
      }
      const V3 sum = d.tau_acc + d.tau_vel + d.tau_grav;
      for (int k = 0; k < 3; ++k) {
        double scale = 0, err = 0;
        for (int i = 0; i < 3; ++i) {
          const auto sk = static_cast<std::size_t>(k);
          scale = std::max({scale, std::abs(d.tau_acc[i].d[sk]), std::abs(d.tau_vel[i].d[sk]),
                            std::abs(d.tau_grav[i].d[sk])});
          err = std::max(err, std::abs(sum[i].d[sk] - d.tau[i].d[sk]));
          if (rest) {
            EXPECT_EQ(d.tau_vel[i].d[sk], 0);
          }
        }
        worst = std::max(worst, err / std::max(scale, 1e-300));
        EXPECT_LT(err, 3 * kSumRel * scale) << "direction " << k;
      }
    }
  }
  std::cout << "worst dual value difference " << worst_value << ", derivative sum error " << worst
            << "\n";
}

}  // namespace
}  // namespace spm
