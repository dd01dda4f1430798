// The vectorized evaluation (spm/simd.hpp) against the scalar reference path (EvalOptions::simd
// = Scalar): every instruction set this machine runs, on the paper's case, on random designs
// and motions (through the home pose, with payload and actuator inertia, resting, far out of
// the workspace), feasible and infeasible.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <memory>
#include <random>

#include "../test_util.hpp"
#include "spm/evaluate.hpp"
#include "spm/paper.hpp"

namespace spm {
namespace {

using Fn = HarmonicTerm::Fn;

/// The lanes keep the scalar path's order of operations (no fused multiply-add); what differs
/// is xsimd's acos and cos in the eigenvalue (a few ulp) and the cancellations that amplify it
/// (kappa up to about 1e3 on these motions): 1e-12 relative, the bound, with room.
constexpr double kRel = 1e-12;

/// A component passing 0 (a torque changing sign) is compared at this share of its series' peak:
/// its value there is a difference of terms of that size, each rounded to about 1e-16 of it.
constexpr double kFloor = 1e-3;

/// The vectorized instruction sets this machine runs (none: the test has nothing to compare).
std::vector<SimdIsa> vector_isas() {
  std::vector<SimdIsa> r;
  for (SimdIsa isa : available_simd_isas())
    if (isa != SimdIsa::Scalar) r.push_back(isa);
  return r;
}

/// |a - b| within kRel of `scale` (the larger of |b| and a floor for values passing 0).
::testing::AssertionResult close(double a, double b, double floor, const char* what,
                                 std::size_t k) {
  const double scale = std::max(std::abs(b), floor);
  if (a == b || std::abs(a - b) <= kRel * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << " at sample " << k << ": " << a << " vs " << b
                                       << " (rel " << std::abs(a - b) / scale << ")";
}

double peak(const std::vector<Eigen::Vector3d>& v) {
  double m = 0;
  for (const Eigen::Vector3d& e : v)
    if (e.allFinite()) m = std::max(m, e.cwiseAbs().maxCoeff());
  return m;
}

/// The same feasibility, reason, time, leg and pose; the metrics to kRel.
void expect_close(const Evaluation& a, const Evaluation& b) {
  ASSERT_EQ(a.feasible, b.feasible)
      << a.infeasibility.message() << " | " << b.infeasibility.message();
  EXPECT_EQ(a.infeasibility.reason, b.infeasibility.reason);
  EXPECT_EQ(a.infeasibility.t, b.infeasibility.t);
  EXPECT_EQ(a.infeasibility.leg, b.infeasibility.leg);
  EXPECT_EQ(a.infeasibility.x.allFinite(), b.infeasibility.x.allFinite());
  if (b.infeasibility.x.allFinite()) {
    EXPECT_EQ(a.infeasibility.x, b.infeasibility.x);
  }
  const Metrics &m = a.metrics, &n = b.metrics;
  EXPECT_EQ(m.samples, n.samples);
  EXPECT_EQ(m.split_samples, n.split_samples);
  const auto mv = test::metric_values(m), nv = test::metric_values(n);
  for (std::size_t i = 0; i < mv.size(); ++i)
    EXPECT_TRUE(close(mv[i].second, nv[i].second, 1e-300, mv[i].first.c_str(), 0));
  EXPECT_EQ(m.link_clearance_at.link_a, n.link_clearance_at.link_a);
  EXPECT_EQ(m.link_clearance_at.link_b, n.link_clearance_at.link_b);
}

/// Every sample of every series to kRel, normwise: a vector's components against its largest at
/// that sample, or kFloor of the series' peak when the vector itself passes near 0.
void expect_close(const TimeSeries& a, const TimeSeries& b) {
  ASSERT_EQ(a.t.size(), b.t.size());
  auto vecs = [&](const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y,
                  const char* what, bool split) {
    const double floor = std::max(kFloor * peak(y), 1e-300);
    for (std::size_t k = 0; k < y.size(); ++k) {
      if (split && !b.split_defined[k]) continue;
      // Normwise: each component against the sample's largest (or the floor).
      const double scale = std::max(floor, y[k].cwiseAbs().maxCoeff());
      for (int i = 0; i < 3; ++i)
        if (!close(x[k][i], y[k][i], scale, what, k)) {
          ADD_FAILURE() << close(x[k][i], y[k][i], scale, what, k).message();
          return;
        }
    }
  };
  for (std::size_t k = 0; k < b.t.size(); ++k) {
    ASSERT_EQ(a.t[k], b.t[k]);
    ASSERT_EQ(a.split_defined[k], b.split_defined[k]) << k;
    ASSERT_TRUE(close(a.cond[k], b.cond[k], 1, "cond", k));
    ASSERT_TRUE(close(a.parallel[k], b.parallel[k], 1e-300, "parallel", k));
    ASSERT_TRUE(close(a.link_clearance_deg[k], b.link_clearance_deg[k], 1e-9, "clearance", k));
  }
  vecs(a.theta, b.theta, "theta", false);
  vecs(a.serial, b.serial, "serial", false);
  vecs(a.thetadot, b.thetadot, "thetadot", false);
  vecs(a.thetaddot, b.thetaddot, "thetaddot", false);
  vecs(a.tau, b.tau, "tau", false);
  vecs(a.tau_acc, b.tau_acc, "tau_acc", true);
  vecs(a.tau_vel, b.tau_vel, "tau_vel", true);
  vecs(a.tau_grav, b.tau_grav, "tau_grav", true);
}

/// Evaluates `samples` with the scalar path and every vectorized ISA, with and without a series
/// and the split, and compares. Returns the scalar evaluation.
Evaluation compare_all(const Model& model, const std::vector<PoseSample>& samples,
                       EvalOptions opts = {}) {
  Data data(model);
  opts.simd = SimdIsa::Scalar;
  TimeSeries ref_series;
  const Evaluation ref = evaluate_trajectory(model, data, samples, opts, &ref_series);
  for (SimdIsa isa : vector_isas()) {
    SCOPED_TRACE(to_string(isa));
    EvalOptions o = opts;
    o.simd = isa;
    TimeSeries series;
    expect_close(evaluate_trajectory(model, data, samples, o, &series), ref);
    expect_close(series, ref_series);
    expect_close(evaluate_trajectory(model, data, samples, o), ref);  // no series: no angles
    o.compute_split = false;
    EvalOptions so = opts;
    so.compute_split = false;
    expect_close(evaluate_trajectory(model, data, samples, o),
                 evaluate_trajectory(model, data, samples, so));
  }
  return ref;
}

/// A random motion about the orientation (psi0, phi0, delta0): two harmonics per angle of
/// amplitude up to `amp` rad.
HarmonicTrajectory random_motion(std::mt19937_64& rng, const Eigen::Vector3d& x0, double amp) {
  std::array<HarmonicAngle, 3> angles;
  for (int a = 0; a < 3; ++a) {
    angles[static_cast<std::size_t>(a)].offset = x0[a];
    for (int h = 0; h < 2; ++h)
      angles[static_cast<std::size_t>(a)].terms.push_back(
          {h ? Fn::Cos : Fn::Sin, test::uniform(rng, 0, amp), test::uniform(rng, 0.3, 3.0),
           test::uniform(rng, -3, 3)});
  }
  return HarmonicTrajectory(angles);
}

TEST(Simd, ThisBuildHasAKernelForThisProcessor) {
#if defined(__x86_64__)
  // Every x86-64 runs SSE2; the build compiles the kernels wherever xsimd is installed, which
  // ./test.sh ensures.
  EXPECT_GE(vector_isas().size(), 1u);
#endif
  for (SimdIsa isa : vector_isas()) EXPECT_EQ(resolve_simd_isa(isa), isa);
  EXPECT_NE(resolve_simd_isa(SimdIsa::Auto), SimdIsa::Auto);
  EXPECT_EQ(resolve_simd_isa(SimdIsa::Scalar), SimdIsa::Scalar);
}

TEST(Simd, PaperCaseEqualsTheScalarPath) {
  const Evaluation ref =
      compare_all(Model(paper_design()), sample(HarmonicTrajectory::paper(), paper_time_grid()));
  EXPECT_TRUE(ref.feasible);
}

TEST(Simd, TheKernelSettlesRegularSamplesItselfWithTheScalarPathsNumbers) {
  // The comparisons above would pass for a kernel that sends every lane to the scalar path:
  // here the kernel alone, lane by lane against evaluate_sample's Data.
  const Model model(paper_design());
  const std::vector<PoseSample> samples = sample(HarmonicTrajectory::paper(), paper_time_grid());
  const simd::ModelConsts c = simd_model_consts(model, EvalOptions{});
  Data d(model);
  for (SimdIsa isa : vector_isas()) {
    SCOPED_TRACE(to_string(isa));
    auto b = std::make_unique<simd::Block>();
    std::size_t settled = 0;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const PoseSample& s = samples[k];
      const int j = static_cast<int>(k % simd::kBlock);
      simd_pack_sample(*b, j, s);
      if (j + 1 < simd::kBlock) continue;
      simd::evaluate_block(isa, c, *b, simd::kBlock, true);
      for (int l = 0; l < simd::kBlock; ++l) {
        const std::size_t n = k + 1 - simd::kBlock + static_cast<std::size_t>(l);
        ASSERT_TRUE(evaluate_sample(model, d, samples[n], EvalOptions{}).ok());
        if (b->ok[l] != 1.0) continue;
        ++settled;
        auto expect_vec = [&](int col, const Eigen::Vector3d& ref, const char* what) {
          const double scale = std::max(1e-300, ref.cwiseAbs().maxCoeff());
          for (int e = 0; e < 3; ++e)
            EXPECT_TRUE(close(b->out[col + e][l], ref[e], scale, what, n));
        };
        for (int i = 0; i < 3; ++i) {
          expect_vec(simd::kV + 3 * i, d.v[i], "v");
          expect_vec(simd::kW + 3 * i, d.w[i], "w");
          expect_vec(simd::kNProx + 3 * i, d.n_prox[i], "n_prox");
          expect_vec(simd::kNDist + 3 * i, d.n_dist[i], "n_dist");
          expect_vec(simd::kUxw + 3 * i, d.uxw[i], "uxw");
        }
        expect_vec(simd::kBdiag, d.Bdiag, "Bdiag");
        expect_vec(simd::kSerial, d.serial_measure, "serial");
        expect_vec(simd::kThetadot, d.thetadot, "thetadot");
        expect_vec(simd::kThetaddot, d.thetaddot, "thetaddot");
        expect_vec(simd::kTau, d.tau, "tau");
        expect_vec(simd::kTauAcc, d.tau_acc, "tau_acc");
        expect_vec(simd::kTauVel, d.tau_vel, "tau_vel");
        expect_vec(simd::kTauGrav, d.tau_grav, "tau_grav");
        EXPECT_TRUE(close(b->out[simd::kCond][l], d.cond, 1, "cond", n));
        EXPECT_TRUE(close(b->out[simd::kDetA][l], d.detA, 1e-300, "detA", n));
        EXPECT_TRUE(close(b->out[simd::kParallel][l], d.parallel_measure, 1e-300, "parallel", n));
        if (HasFailure()) return;
      }
    }
    // The paper's path is regular: every whole block's lane is the kernel's own.
    EXPECT_EQ(settled, samples.size() / simd::kBlock * simd::kBlock);
  }
}

TEST(Simd, RandomDesignsAndMotionsFeasibleOrNotEqualTheScalarPath) {
  std::mt19937_64 rng(20261218);
  int feasible = 0, infeasible = 0;
  std::map<Reason, int> reasons;
  for (int trial = 0; trial < 60; ++trial) {
    SCOPED_TRACE(trial);
    DesignParams p;
    Eigen::Vector3d x0;
    test::random_design_and_pose(rng, p, x0);
    if (trial % 3 == 1) {  // payload and actuator inertia
      p.payload_mass = test::uniform(rng, 0.1, 5);
      p.payload_com = Eigen::Vector3d(0.01, -0.02, 0.3);
      p.payload_inertia = Eigen::Vector3d(0.02, 0.03, 0.01).asDiagonal();
      p.actuator_inertia = {0.001, 0.002, 0.003};
    }
    // Small motions stay feasible; large ones leave the workspace or meet singularities.
    const double amp = trial % 2 ? 0.1 : 1.2;
    const HarmonicTrajectory traj = random_motion(rng, x0, amp);
    const Evaluation ref = compare_all(Model(p), sample(traj, TimeGrid{0, 4, 0.004}));
    ++(ref.feasible ? feasible : infeasible);
    ++reasons[ref.infeasibility.reason];
    if (HasFailure()) return;
  }
  // Both kinds are exercised, and more than one reason.
  EXPECT_GT(feasible, 10);
  EXPECT_GT(infeasible, 10);
  EXPECT_GE(reasons.size(), 3u);
}

TEST(Simd, ThroughTheHomePoseAndAtRestEqualTheScalarPath) {
  // phi = 0.3 sin(t): the split is undefined at t = 0, pi (sin phi = 0 exactly at t = 0).
  const HarmonicTrajectory home({HarmonicAngle{0.2, {{Fn::Sin, 0.4, 0.7, 0}}},
                                 HarmonicAngle{0, {{Fn::Sin, 0.3, 1.0, 0}}},
                                 HarmonicAngle{-0.2, {{Fn::Cos, 0.4, 0.7, 0}}}});
  DesignParams other = paper_design();
  other.alpha1 = 1.2;
  other.beta = 0.6;
  for (const DesignParams& p : {paper_design(), other}) {
    const Evaluation ref = compare_all(Model(p), sample(home, TimeGrid{0, 6.3, 0.001}));
    EXPECT_TRUE(ref.feasible) << ref.infeasibility.message();
    EXPECT_LT(ref.metrics.split_samples, ref.metrics.samples);  // the home pose is on the path
  }
  // At rest: the velocity terms vanish exactly on both paths.
  const HarmonicTrajectory rest(
      {HarmonicAngle{0.3, {}}, HarmonicAngle{0.4, {}}, HarmonicAngle{-0.3, {}}});
  const Model model(other);
  const Evaluation ref = compare_all(model, sample(rest, TimeGrid{0, 1, 0.1}));
  EXPECT_TRUE(ref.feasible);
  EvalOptions o;
  o.simd = resolve_simd_isa(SimdIsa::Auto);
  Data data(model);
  TimeSeries s;
  evaluate_trajectory(model, data, sample(rest, TimeGrid{0, 1, 0.1}), o, &s);
  for (const Eigen::Vector3d& v : s.tau_vel) EXPECT_EQ(v, Eigen::Vector3d::Zero());
}

TEST(Simd, ANonFiniteSampleAndAnEmptyTrajectoryAreReportedAsOnTheScalarPath) {
  const Model model(paper_design());
  std::vector<PoseSample> samples = sample(HarmonicTrajectory::paper(), paper_time_grid());
  samples[45].omegadot[1] = std::numeric_limits<double>::quiet_NaN();  // lane 5 of block 2
  const Evaluation ref = compare_all(model, samples);
  EXPECT_EQ(ref.infeasibility.reason, Reason::NonFiniteInput);
  EXPECT_EQ(ref.metrics.samples, 45u);
  const Evaluation empty = compare_all(model, {});
  EXPECT_EQ(empty.infeasibility.reason, Reason::EmptyTrajectory);
  // A trajectory of fewer samples than one register: the padding lanes change nothing.
  samples.resize(3);
  EXPECT_TRUE(compare_all(model, samples).feasible);
}

TEST(Simd, TolerancesAtTheMarginGoToTheScalarPath) {
  // The serial and parallel tolerances set just below and above the trajectory's own margins:
  // the feasibility must flip where the scalar path's does, sample for sample.
  const Model model(paper_design());
  const std::vector<PoseSample> samples = sample(HarmonicTrajectory::paper(), paper_time_grid());
  const Evaluation free = compare_all(model, samples);
  ASSERT_TRUE(free.feasible);
  for (double f : {1 - 1e-7, 1 - 1e-9, 1 - 1e-15, 1.0, 1 + 1e-15, 1 + 1e-12, 1 + 1e-9, 1 + 1e-7}) {
    EvalOptions o;
    o.serial_tol = free.metrics.serial_margin * f;
    compare_all(model, samples, o);
    EvalOptions q;
    q.parallel_tol = free.metrics.parallel_margin * f;
    compare_all(model, samples, q);
  }
}

}  // namespace
}  // namespace spm

namespace spm {
namespace {

TEST(ClearanceScreen, SkippedSamplesNeverChangeTheLeastClearanceNorWhereItIs) {
  // Without a sink, evaluate_trajectory computes a sample's clearance only where it could be
  // the least; with a sink, at every sample. Both must give the same least value, time and pair,
  // bit for bit: on random designs and motions (crossing links among them: clearance 0), both
  // link layer settings, both paths.
  std::mt19937_64 rng(918);
  int crossing = 0, positive = 0;
  for (int trial = 0; trial < 60; ++trial) {
    SCOPED_TRACE(trial);
    DesignParams p;
    Eigen::Vector3d x0;
    test::random_design_and_pose(rng, p, x0);
    p.link_layers = trial % 2 ? LinkLayers::Nested : LinkLayers::Single;
    const HarmonicTrajectory traj = random_motion(rng, x0, trial % 3 ? 0.15 : 0.5);
    const std::vector<PoseSample> samples = sample(traj, TimeGrid{0, 5, 0.002});
    const Model model(p);
    Data data(model);
    for (SimdIsa isa : {SimdIsa::Scalar, SimdIsa::Auto}) {
      EvalOptions o;
      o.simd = isa;
      TimeSeries series;
      const Evaluation all = evaluate_trajectory(model, data, samples, o, &series);
      const Evaluation screened = evaluate_trajectory(model, data, samples, o);
      EXPECT_EQ(screened.metrics.samples, all.metrics.samples);
      EXPECT_EQ(screened.metrics.link_clearance_deg, all.metrics.link_clearance_deg);
      const double ta = screened.metrics.link_clearance_at.t_s,
                   tb = all.metrics.link_clearance_at.t_s;
      EXPECT_TRUE(ta == tb || (std::isnan(ta) && std::isnan(tb))) << ta << " " << tb;
      EXPECT_EQ(screened.metrics.link_clearance_at.link_a, all.metrics.link_clearance_at.link_a);
      EXPECT_EQ(screened.metrics.link_clearance_at.link_b, all.metrics.link_clearance_at.link_b);
      if (isa == SimdIsa::Scalar && all.metrics.samples > 0)
        ++(all.metrics.link_clearance_deg == 0 ? crossing : positive);
    }
  }
  EXPECT_GT(crossing, 3);
  EXPECT_GT(positive, 10);
}

}  // namespace
}  // namespace spm
