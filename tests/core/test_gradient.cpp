// trajectory_gradient's two builds of the per-sample code (baseline x86-64 and AVX-512, picked at
// run time): the same numbers to the bit, and values equal to the double path's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "../test_util.hpp"
#include "spm/evaluate.hpp"
#include "spm/gradient.hpp"
#include "spm/paper.hpp"
#include "spm/trajectory.hpp"

namespace spm {
namespace {

struct Serial {
  template <class F>
  void operator()(std::size_t n, F&& f) const {
    for (std::size_t k = 0; k < n; ++k) f(k);
  }
};

/// Bitwise equality of two doubles (0 and -0 differ, NaN equals itself).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// Expects a and b equal to the bit in value and every derivative.
void expect_same(const DesignDual& a, const DesignDual& b, const std::string& what) {
  EXPECT_TRUE(same_bits(a.v, b.v)) << what << ": " << a.v << " vs " << b.v;
  for (int j = 0; j < kMaxDesignDirections; ++j)
    EXPECT_TRUE(same_bits(a.d[j], b.d[j]))
        << what << " d" << j << ": " << a.d[j] << " vs " << b.d[j];
}

void expect_same(const Eigen::Matrix<DesignDual, 3, 1>& a, const Eigen::Matrix<DesignDual, 3, 1>& b,
                 const std::string& what) {
  for (int i = 0; i < 3; ++i) expect_same(a[i], b[i], what + "[" + std::to_string(i) + "]");
}

/// Design p with all 8 directions seeded (arcs, cone angles, size, densities).
DesignParamsTpl<DesignDual> seeded(const DesignParams& p) {
  DesignParamsTpl<DesignDual> pd = p.cast<DesignDual>();
  pd.alpha1 = DesignDual::variable(p.alpha1, 0);
  pd.alpha2 = DesignDual::variable(p.alpha2, 1);
  pd.beta = DesignDual::variable(p.beta, 2);
  pd.gamma = DesignDual::variable(p.gamma, 3);
  pd.radius = DesignDual::variable(p.radius, 4);
  pd.rho1 = DesignDual::variable(p.rho1, 5);
  pd.rho2 = DesignDual::variable(p.rho2, 6);
  pd.rhoP = DesignDual::variable(p.rhoP, 7);
  return pd;
}

/// The paper's design and feasible designs around it (other arcs, cones and size, with a payload).
std::vector<DesignParams> designs(const std::vector<PoseSample>& samples) {
  std::vector<DesignParams> out{paper_design()};
  std::mt19937_64 rng(13);
  for (int attempt = 0; attempt < 50 && out.size() < 3; ++attempt) {
    DesignParams p = paper_design();
    p.alpha1 = test::uniform(rng, 70, 100) * test::kDeg;
    p.alpha2 = test::uniform(rng, 80, 105) * test::kDeg;
    p.beta = test::uniform(rng, 35, 55) * test::kDeg;
    p.gamma = test::uniform(rng, 20, 40) * test::kDeg;
    p.radius = test::uniform(rng, 0.1, 1.5);
    p.payload_mass = test::uniform(rng, 0, 2);
    const Model model(p);
    Data data(model);
    if (evaluate_trajectory(model, data, samples, EvalOptions{}).feasible) out.push_back(p);
  }
  return out;
}

TEST(GradientIsa, Avx512AndBaselineGiveTheSameBits) {
  if (best_gradient_isa() != GradientIsa::Avx512) GTEST_SKIP() << "this CPU has no AVX-512";
  const auto samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.01});
  const auto ds = designs(samples);
  ASSERT_EQ(ds.size(), 3u);
  for (const DesignParams& p : ds) {
    TrajectoryGradient a, b;
    trajectory_gradient(seeded(p), samples, EvalOptions{}, a, Serial{}, GradientIsa::Baseline);
    trajectory_gradient(seeded(p), samples, EvalOptions{}, b, Serial{}, GradientIsa::Avx512);
    ASSERT_EQ(a.tau.size(), samples.size());
    ASSERT_EQ(b.tau.size(), samples.size());
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const std::string at = " at sample " + std::to_string(k);
      expect_same(a.tau[k], b.tau[k], "tau" + at);
      expect_same(a.serial[k], b.serial[k], "serial" + at);
      expect_same(a.thetadot[k], b.thetadot[k], "thetadot" + at);
      expect_same(a.tau_acc[k], b.tau_acc[k], "tau_acc" + at);
      expect_same(a.tau_vel[k], b.tau_vel[k], "tau_vel" + at);
      expect_same(a.tau_grav[k], b.tau_grav[k], "tau_grav" + at);
      expect_same(a.cond[k], b.cond[k], "cond" + at);
      expect_same(a.parallel[k], b.parallel[k], "parallel" + at);
      expect_same(a.link_clearance_deg[k], b.link_clearance_deg[k], "clearance" + at);
      EXPECT_EQ(a.split[k], b.split[k]) << at;
    }
    expect_same(a.rms_torque, b.rms_torque, "rms_torque");
    expect_same(a.energy, b.energy, "energy");
    expect_same(a.mean_inverse_cond, b.mean_inverse_cond, "mean_inverse_cond");
    expect_same(a.gravity_rms_share, b.gravity_rms_share, "gravity_rms_share");
  }
}

/// Expects the dual's value to be the double path's x to rounding (1e-12 relative: the double
/// path's own formulas are not all the dual path's to the bit).
#define EXPECT_VALUE(dual, x) EXPECT_NEAR((dual).v, (x), 1e-12 * std::max(1.0, std::abs(x)))

TEST(GradientIsa, ValuesAreTheDoublePaths) {
  // Every build: the dual values are the double path's, sample by sample.
  const auto samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.01});
  const auto ds = designs(samples);
  ASSERT_EQ(ds.size(), 3u);
  std::vector<GradientIsa> isas{GradientIsa::Baseline};
  if (best_gradient_isa() == GradientIsa::Avx512) isas.push_back(GradientIsa::Avx512);
  for (const DesignParams& p : ds)
    for (const GradientIsa isa : isas) {
      const Model model(p);
      Data data(model);
      TimeSeries s;
      const Evaluation e = evaluate_trajectory(model, data, samples, EvalOptions{}, &s);
      ASSERT_TRUE(e.feasible);
      TrajectoryGradient g;
      trajectory_gradient(seeded(p), samples, EvalOptions{}, g, Serial{}, isa);
      for (std::size_t k = 0; k < samples.size(); ++k) {
        EXPECT_VALUE(g.cond[k], s.cond[k]) << k;
        EXPECT_VALUE(g.parallel[k], s.parallel[k]) << k;
        EXPECT_VALUE(g.link_clearance_deg[k], s.link_clearance_deg[k]) << k;
        ASSERT_EQ(g.split[k], s.split_defined[k]) << k;
        for (int i = 0; i < 3; ++i) {
          EXPECT_VALUE(g.tau[k][i], s.tau[k][i]) << k;
          EXPECT_VALUE(g.serial[k][i], s.serial[k][i]) << k;
          EXPECT_VALUE(g.thetadot[k][i], s.thetadot[k][i]) << k;
          if (!g.split[k]) continue;
          EXPECT_VALUE(g.tau_acc[k][i], s.tau_acc[k][i]) << k;
          EXPECT_VALUE(g.tau_vel[k][i], s.tau_vel[k][i]) << k;
          EXPECT_VALUE(g.tau_grav[k][i], s.tau_grav[k][i]) << k;
        }
      }
      EXPECT_VALUE(g.rms_torque, e.metrics.rms_torque_Nm);
      EXPECT_VALUE(g.energy, e.metrics.energy_J);
      EXPECT_VALUE(g.mean_inverse_cond, e.metrics.mean_inverse_cond);
    }
}

/// Equal in value and every derivative (0 and -0 equal, NaN equal to NaN).
void expect_equal(const DesignDual& a, const DesignDual& b, const std::string& what) {
  auto eq = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
  EXPECT_TRUE(eq(a.v, b.v)) << what << ": " << a.v << " vs " << b.v;
  for (int j = 0; j < kMaxDesignDirections; ++j)
    EXPECT_TRUE(eq(a.d[j], b.d[j])) << what << " d" << j << ": " << a.d[j] << " vs " << b.d[j];
}

/// NaN in the value and every derivative.
bool all_nan(const DesignDual& a) {
  if (!std::isnan(a.v)) return false;
  for (double x : a.d)
    if (!std::isnan(x)) return false;
  return true;
}

/// A tilt about a fixed horizontal axis through the home pose (phi = 0 at t = 0, where the
/// split is not defined), with its rates.
std::vector<PoseSample> through_home() {
  std::vector<PoseSample> out;
  const Eigen::Vector3d axis(std::cos(0.4), std::sin(0.4), 0);
  for (int k = -20; k <= 20; ++k) {
    const double t = 0.05 * k, phi = 0.4 * std::sin(t), phid = 0.4 * std::cos(t);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(phi, axis).toRotationMatrix();
    out.push_back(pose_from_rotation(t, R, phid * axis, -phi * axis));
  }
  return out;
}

/// The ISAs this CPU runs.
std::vector<GradientIsa> isas() {
  std::vector<GradientIsa> v{GradientIsa::Baseline};
  if (best_gradient_isa() == GradientIsa::Avx512) v.push_back(GradientIsa::Avx512);
  return v;
}

TEST(GradientSample, MatchesTheTemplatedKinematicsAndDynamics) {
  // gradient.cpp's own per-sample code (plain sample data, shared dynamics terms, vectorized
  // eigenvalue derivatives) against kinematics.hpp, clearance.hpp and dynamics.hpp in duals:
  // the same numbers, value and derivatives, on the paper's trajectory and one through phi = 0.
  const auto paper = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.01});
  const auto home = through_home();
  ASSERT_EQ(home[20].sin_phi, 0.0);
  const auto ds = designs(paper);
  ASSERT_EQ(ds.size(), 3u);
  for (const auto* samples : {&paper, &home})
    for (const DesignParams& p : ds) {
      {
        const Model model(p);
        Data data(model);
        ASSERT_TRUE(evaluate_trajectory(model, data, *samples, EvalOptions{}).feasible);
      }
      const ModelTpl<DesignDual> model(seeded(p), true);
      for (const GradientIsa isa : isas()) {
        TrajectoryGradient g;
        trajectory_gradient(seeded(p), *samples, EvalOptions{}, g, Serial{}, isa);
        for (std::size_t k = 0; k < samples->size(); ++k) {
          const PoseSample& s = (*samples)[k];
          const std::string at = " at sample " + std::to_string(k);
          DataTpl<DesignDual> d(model);
          ASSERT_EQ(inverse_kinematics_axes(model, d, s.Rp.cast<DesignDual>()), KinStatus::Ok);
          expect_equal(g.link_clearance_deg[k], link_clearance(model, d).degrees(), "clr" + at);
          jacobian(model, d);
          condition_number(model, d);
          rates(model, d, s.omega.cast<DesignDual>(), s.omegadot.cast<DesignDual>());
          inverse_dynamics(model, d);
          expect_equal(g.cond[k], d.cond, "cond" + at);
          expect_equal(g.parallel[k], d.parallel_measure, "parallel" + at);
          for (int i = 0; i < 3; ++i) {
            const std::string ai = at + " [" + std::to_string(i) + "]";
            expect_equal(g.tau[k][i], d.tau[i], "tau" + ai);
            expect_equal(g.serial[k][i], d.serial_measure[i], "serial" + ai);
            expect_equal(g.thetadot[k][i], d.thetadot[i], "thetadot" + ai);
          }
          ASSERT_EQ(g.split[k] != 0, split_defined_at(s, EvalOptions{})) << at;
          if (!g.split[k]) continue;
          dynamics_split(model, d, s.accel.cast<DesignDual>());
          for (int i = 0; i < 3; ++i) {
            const std::string ai = at + " [" + std::to_string(i) + "]";
            expect_equal(g.tau_acc[k][i], d.tau_acc[i], "tau_acc" + ai);
            expect_equal(g.tau_vel[k][i], d.tau_vel[i], "tau_vel" + ai);
            expect_equal(g.tau_grav[k][i], d.tau_grav[i], "tau_grav" + ai);
          }
        }
      }
    }
}

TEST(GradientSample, APoseWithoutAnIkRootIsNaNNotTheLastSamplesNumbers) {
  // The per-thread workspace keeps the last sample's axes: a pose without an IK root (outside
  // trajectory_gradient's precondition) after a feasible one gets NaN in every entry, on both
  // instruction sets.
  DesignParams p = paper_design();
  p.alpha1 = p.alpha2 = 60 * test::kDeg;  // short arcs: a small workspace
  const ModelTpl<DesignDual> model(seeded(p), true);
  const auto paper = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.01});
  PoseSample far = paper[0];
  {
    const Model m(p);
    Data d(m);
    ASSERT_EQ(inverse_kinematics_axes(m, d, paper[0].Rp), KinStatus::Ok);
    // The least tilt about x (5 deg steps) without an IK root.
    double tilt = 0;
    do {
      tilt += 5;
      far.Rp = Eigen::AngleAxisd(tilt * test::kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
    } while (tilt < 180 && inverse_kinematics_axes(m, d, far.Rp) == KinStatus::Ok);
    ASSERT_EQ(inverse_kinematics_axes(m, d, far.Rp), KinStatus::NoIkRoot) << tilt;
  }
  for (const GradientIsa isa : isas()) {
    TrajectoryGradient g;
    for (auto* v : {&g.tau, &g.serial, &g.thetadot, &g.tau_acc, &g.tau_vel, &g.tau_grav})
      v->resize(2);
    for (auto* v : {&g.cond, &g.parallel, &g.link_clearance_deg, &g.power}) v->resize(2);
    g.split.resize(2);
    trajectory_gradient_sample(model, paper[0], EvalOptions{}, g, 0, isa);
    trajectory_gradient_sample(model, far, EvalOptions{}, g, 1, isa);
    EXPECT_TRUE(std::isfinite(g.tau[0][0].v) && std::isfinite(g.cond[0].v));
    auto all_nan = [](const DesignDual& x) {
      bool nan = std::isnan(x.v);
      for (double dk : x.d) nan = nan && std::isnan(dk);
      return nan;
    };
    for (int i = 0; i < 3; ++i)
      for (const auto* v : {&g.tau, &g.serial, &g.thetadot, &g.tau_acc, &g.tau_vel, &g.tau_grav})
        EXPECT_TRUE(all_nan((*v)[1][i]));
    for (const auto* v : {&g.cond, &g.parallel, &g.link_clearance_deg, &g.power})
      EXPECT_TRUE(all_nan((*v)[1]));
    EXPECT_EQ(g.split[1], 0);
  }
}

TEST(GradientRequest, PartsTurnedOffLeaveTheRestBitForBit) {
  // Without the clearance, the split or both: every other per-sample entry and metric has the
  // full computation's bits; the parts turned off are NaN throughout (never a silent 0).
  const auto paper = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.01});
  const auto home = through_home();
  const auto ds = designs(paper);
  ASSERT_EQ(ds.size(), 3u);
  for (const auto* samples : {&paper, &home})
    for (const DesignParams& p : ds)
      for (const GradientIsa isa : isas()) {
        TrajectoryGradient full;
        trajectory_gradient(seeded(p), *samples, EvalOptions{}, full, Serial{}, isa);
        for (const GradientRequest want :
             {GradientRequest{false, true}, GradientRequest{true, false},
              GradientRequest{false, false}}) {
          TrajectoryGradient g;
          trajectory_gradient(seeded(p), *samples, EvalOptions{}, g, Serial{}, isa, want);
          for (std::size_t k = 0; k < samples->size(); ++k) {
            const std::string at = " at sample " + std::to_string(k);
            expect_same(g.tau[k], full.tau[k], "tau" + at);
            expect_same(g.serial[k], full.serial[k], "serial" + at);
            expect_same(g.thetadot[k], full.thetadot[k], "thetadot" + at);
            expect_same(g.cond[k], full.cond[k], "cond" + at);
            expect_same(g.parallel[k], full.parallel[k], "parallel" + at);
            expect_same(g.power[k], full.power[k], "power" + at);
            if (want.clearance)
              expect_same(g.link_clearance_deg[k], full.link_clearance_deg[k], "clr" + at);
            else
              EXPECT_TRUE(all_nan(g.link_clearance_deg[k])) << at;
            if (want.split) {
              EXPECT_EQ(g.split[k], full.split[k]) << at;
              expect_same(g.tau_acc[k], full.tau_acc[k], "tau_acc" + at);
              expect_same(g.tau_vel[k], full.tau_vel[k], "tau_vel" + at);
              expect_same(g.tau_grav[k], full.tau_grav[k], "tau_grav" + at);
            } else {
              EXPECT_EQ(g.split[k], 0) << at;
              for (int i = 0; i < 3; ++i)
                EXPECT_TRUE(all_nan(g.tau_acc[k][i]) && all_nan(g.tau_vel[k][i]) &&
                            all_nan(g.tau_grav[k][i]))
                    << at;
            }
          }
          expect_same(g.rms_torque, full.rms_torque, "rms_torque");
          expect_same(g.energy, full.energy, "energy");
          expect_same(g.mean_inverse_cond, full.mean_inverse_cond, "mean_inverse_cond");
          expect_same(g.moving_mass, full.moving_mass, "moving_mass");
          for (const DesignDual TrajectoryGradient::*m :
               {&TrajectoryGradient::rms_tau_acc, &TrajectoryGradient::rms_tau_vel,
                &TrajectoryGradient::rms_tau_grav, &TrajectoryGradient::rms_tau_split,
                &TrajectoryGradient::gravity_rms_share}) {
            if (want.split)
              expect_same(g.*m, full.*m, "split metric");
            else
              EXPECT_TRUE(all_nan(g.*m));
          }
        }
      }
}

TEST(GradientRequest, SplitMetricsWithoutSplitSamplesAreZeroInAReusedResult) {
  // A result reused for a call whose split has no sample (compute_split off) gets the split
  // metrics of a fresh one (0), not the earlier call's numbers.
  const auto paper = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.01});
  TrajectoryGradient g;
  trajectory_gradient(seeded(paper_design()), paper, EvalOptions{}, g, Serial{});
  ASSERT_GT(g.rms_tau_acc.v, 0);
  EvalOptions no_split;
  no_split.compute_split = false;
  trajectory_gradient(seeded(paper_design()), paper, no_split, g, Serial{});
  const TrajectoryGradient fresh;
  expect_same(g.rms_tau_acc, fresh.rms_tau_acc, "rms_tau_acc");
  expect_same(g.rms_tau_vel, fresh.rms_tau_vel, "rms_tau_vel");
  expect_same(g.rms_tau_grav, fresh.rms_tau_grav, "rms_tau_grav");
  expect_same(g.rms_tau_split, fresh.rms_tau_split, "rms_tau_split");
  expect_same(g.gravity_rms_share, fresh.gravity_rms_share, "gravity_rms_share");
}

TEST(DualArithmetic, TimesAPlainNumberScalesTheDerivatives) {
  // Dual * double: the product rule's value and derivatives, without the 0 * value term (a
  // derivative stays finite where the value is infinite).
  DesignDual a = DesignDual::variable(-1.5, 2);
  a.d[5] = 0.25;
  const DesignDual b = a * 3.0, c = 3 * a, ref = a * DesignDual(3.0);
  expect_same(b, ref, "a * 3.0");
  expect_same(c, ref, "3 * a");
  DesignDual inf = DesignDual::variable(std::numeric_limits<double>::infinity(), 0);
  EXPECT_EQ((inf * 2.0).d[0], 2.0);
  EXPECT_EQ((inf * 2.0).d[1], 0.0);
}

}  // namespace
}  // namespace spm
