// Evaluation in constant memory (evaluate.hpp's grid overload, GridSampler, SampleSink): the
// same numbers, bit for bit, as the evaluation of the whole sampled trajectory (the reference).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cstring>
#include <numbers>

#include "../test_util.hpp"
#include "spm/evaluate.hpp"
#include "spm/paper.hpp"

namespace spm {
namespace {

/// Every field of two pose samples, bit for bit.
void expect_same(const PoseSample& a, const PoseSample& b, std::size_t k) {
  EXPECT_EQ(a.t, b.t) << k;
  EXPECT_EQ(a.x, b.x) << k;
  EXPECT_EQ(a.xdot, b.xdot) << k;
  EXPECT_EQ(a.xddot, b.xddot) << k;
  EXPECT_EQ(a.Rp, b.Rp) << k;
  EXPECT_EQ(a.omega, b.omega) << k;
  EXPECT_EQ(a.omegadot, b.omegadot) << k;
  EXPECT_EQ(a.accel, b.accel) << k;
  EXPECT_EQ(a.sin_phi, b.sin_phi) << k;
}

/// Metrics compared by their bytes: equal numbers, the same NaN where there is one.
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
void expect_same(const Evaluation& a, const Evaluation& b) {
  EXPECT_EQ(a.feasible, b.feasible);
  EXPECT_EQ(a.stopped, b.stopped);
  EXPECT_EQ(a.infeasibility.reason, b.infeasibility.reason);
  EXPECT_TRUE(same_bits(a.infeasibility.t, b.infeasibility.t));
  EXPECT_EQ(a.infeasibility.leg, b.infeasibility.leg);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(same_bits(a.infeasibility.x[i], b.infeasibility.x[i]));
  const Metrics &m = a.metrics, &n = b.metrics;
  EXPECT_EQ(m.samples, n.samples);
  EXPECT_EQ(m.split_samples, n.split_samples);
  const auto mv = test::metric_values(m), nv = test::metric_values(n);
  for (std::size_t i = 0; i < mv.size(); ++i)
    EXPECT_TRUE(same_bits(mv[i].second, nv[i].second)) << mv[i].first;
  EXPECT_TRUE(same_bits(m.link_clearance_at.t_s, n.link_clearance_at.t_s));
  EXPECT_EQ(m.link_clearance_at.link_a, n.link_clearance_at.link_a);
}

void expect_same(const TimeSeries& a, const TimeSeries& b) {
  ASSERT_EQ(a.t.size(), b.t.size());
  for (std::size_t k = 0; k < a.t.size(); ++k) {
    EXPECT_EQ(a.t[k], b.t[k]);
    EXPECT_EQ(a.x[k], b.x[k]) << k;
    EXPECT_EQ(a.theta[k], b.theta[k]) << k;
    EXPECT_EQ(a.thetadot[k], b.thetadot[k]) << k;
    EXPECT_EQ(a.thetaddot[k], b.thetaddot[k]) << k;
    EXPECT_EQ(a.tau[k], b.tau[k]) << k;
    EXPECT_EQ(a.serial[k], b.serial[k]) << k;
    EXPECT_EQ(a.parallel[k], b.parallel[k]) << k;
    EXPECT_EQ(a.split_defined[k], b.split_defined[k]) << k;
    if (a.split_defined[k]) {
      EXPECT_EQ(a.tau_acc[k], b.tau_acc[k]) << k;
      EXPECT_EQ(a.tau_vel[k], b.tau_vel[k]) << k;
      EXPECT_EQ(a.tau_grav[k], b.tau_grav[k]) << k;
    }
    EXPECT_EQ(a.cond[k], b.cond[k]) << k;
    EXPECT_EQ(a.link_clearance_deg[k], b.link_clearance_deg[k]) << k;
  }
}

Eigen::Vector4d quat_of(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return {q.w(), q.x(), q.y(), q.z()};
}

/// A rotation path through the home pose at t = 0, as sampled unit quaternions (the angles are
/// unwrapped across samples, so blocks must carry the previous sample over).
QuaternionTrajectory through_home() {
  std::vector<double> times;
  std::array<std::vector<double>, 4> q;
  for (int k = -60; k <= 60; ++k) {
    const double t = 0.05 * k;
    times.push_back(t);
    const Eigen::Vector4d v = quat_of(
        test::expmap({0.5 * std::sin(1.3 * t), -0.3 * std::sin(0.9 * t), 2.5 * std::sin(0.5 * t)}));
    for (int c = 0; c < 4; ++c) q[static_cast<std::size_t>(c)].push_back(v[c]);
  }
  return QuaternionTrajectory(times, q);
}

TEST(Streaming, GridSamplerGivesSamplesBitsInAnyBlockSize) {
  const QuaternionTrajectory traj = through_home();
  const TimeGrid grid{-2.9, 2.9, 0.0007};  // 8287 samples: blocks do not divide them
  const std::vector<PoseSample> all = sample(traj, grid);
  for (std::size_t block : {std::size_t{1}, std::size_t{7}, kStopCheckSamples, all.size() + 5}) {
    GridSampler g(traj, grid);
    ASSERT_EQ(g.size(), all.size());
    std::vector<PoseSample> out;
    std::size_t k = 0;
    while (g.next(block, out)) {
      ASSERT_LE(out.size(), block);
      for (const PoseSample& s : out) expect_same(s, all[k], k), ++k;
      if (HasFailure()) return;
    }
    EXPECT_EQ(k, all.size()) << block;
  }
}

TEST(Streaming, GridEvaluationIsTheSampledTrajectorysBitForBit) {
  const QuaternionTrajectory home = through_home();
  const HarmonicTrajectory& paper = HarmonicTrajectory::paper();
  struct Case {
    const char* what;
    DesignParams design;
    const Trajectory* traj;
    TimeGrid grid;
  };
  // alpha1 = 42, alpha2 = 88 deg: a parallel singularity at t = 4.02 s, in the grid's 2nd block
  DesignParams narrow = paper_design();
  narrow.alpha1 = 42.0 * std::numbers::pi / 180;
  narrow.alpha2 = 88.0 * std::numbers::pi / 180;
  DesignParams other = paper_design();
  other.alpha1 = 1.2;
  other.beta = 0.6;
  DesignParams heavy = paper_design();  // torques ~1e160: the sums overflow at the last sample
  heavy.rho1 = heavy.rho2 = 1e160;
  const std::vector<Case> cases = {
      {"overflowing sums: non_finite at the last sample", heavy, &paper, {0, 6.5, 0.0005}},
      {"paper", paper_design(), &paper, {0, 6.5, 0.0005}},  // 13001 samples, 4 blocks
      {"other design, through home", other, &home, {-2.9, 2.9, 0.0007}},
      {"infeasible", narrow, &paper, {0, 6.5, 0.0005}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const Model model(c.design);
    Data data(model);
    TimeSeries ref_series, series;
    const Evaluation ref =
        evaluate_trajectory(model, data, sample(*c.traj, c.grid), EvalOptions{}, &ref_series);
    TimeSeriesSink sink(series);
    const Evaluation ev = evaluate_trajectory(model, data, *c.traj, c.grid, EvalOptions{}, &sink);
    expect_same(ev, ref);
    expect_same(series, ref_series);
    // Without a sink: the same metrics (the angles are then not computed).
    expect_same(evaluate_trajectory(model, data, *c.traj, c.grid, EvalOptions{}), ref);
  }
  Data data{Model(narrow)};
  const Evaluation bad =
      evaluate_trajectory(Model(narrow), data, paper, TimeGrid{0, 6.5, 0.0005}, EvalOptions{});
  EXPECT_FALSE(bad.feasible);
  EXPECT_NE(bad.infeasibility.reason, Reason::None);
  EXPECT_EQ(bad.infeasibility.reason, Reason::ParallelSingularity);
  EXPECT_GT(bad.metrics.samples, kStopCheckSamples);  // past the first block
}

TEST(Streaming, AStopEndsTheGridEvaluationBetweenBlocksAsTheSampledOnes) {
  const Model model(paper_design());
  Data data(model);
  std::atomic<int> stop{1};  // set before the start: the first block runs, then it stops
  EvalOptions o;
  o.stop = &stop;
  const TimeGrid grid{0, 6.5, 0.0005};
  const Evaluation ev = evaluate_trajectory(model, data, HarmonicTrajectory::paper(), grid, o);
  const Evaluation ref =
      evaluate_trajectory(model, data, sample(HarmonicTrajectory::paper(), grid), o);
  EXPECT_TRUE(ev.stopped);
  EXPECT_EQ(ev.metrics.samples, kStopCheckSamples);
  expect_same(ev, ref);
}

}  // namespace
}  // namespace spm
