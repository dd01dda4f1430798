// trajectory_gradient's two builds of the per-sample code (baseline x86-64 and AVX-512, picked at
// run time): the same numbers to the bit, and values equal to the double path's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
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

}  // namespace
}  // namespace spm
