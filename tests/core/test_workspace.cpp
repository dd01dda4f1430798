// workspace_gci's fast path (the vectorized kernel, the screened clearance, a visiting order)
// against its scalar reference path (EvalOptions::simd = Scalar): the same reachable share and
// link clearance bit for bit, the GCI to 1e-12 relative, on random designs (feasible, partly
// and wholly unreachable, links crossing), regions and sample counts.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "../test_util.hpp"
#include "spm/paper.hpp"
#include "spm/workspace.hpp"

namespace spm {
namespace {

using test::kDeg;
using test::uniform;

/// The fast path's kappa is the kernel's (xsimd's acos and cos in the eigenvalue, a few ulp).
constexpr double kRel = 1e-12;

/// Every instruction set this machine runs, Auto first (Scalar: the reference itself).
std::vector<SimdIsa> isas() {
  std::vector<SimdIsa> r{SimdIsa::Auto};
  for (SimdIsa isa : available_simd_isas())
    if (isa != SimdIsa::Scalar) r.push_back(isa);
  return r;
}

WorkspaceRegion region(double tilt_deg, double torsion_deg, std::size_t samples) {
  WorkspaceRegion r;
  r.tilt_max = tilt_deg * kDeg;
  r.torsion_lo = -torsion_deg * kDeg;
  r.torsion_hi = torsion_deg * kDeg;
  r.samples = samples;
  return r;
}

/// What the designs covered: the cases the fast path must get right besides the regular one.
struct Coverage {
  int partly_unreachable = 0, unreachable = 0, crossing = 0, clear = 0;
};

/// Compares every fast variant (each ISA, with and without the visiting order) with the scalar
/// path on `model` over `orientations`.
void expect_same(const Model& model, const std::vector<Eigen::Matrix3d>& orientations,
                 const std::vector<std::uint32_t>& order, Coverage& cov, const std::string& what) {
  Data data(model);
  EvalOptions scalar;
  scalar.simd = SimdIsa::Scalar;
  const WorkspaceResult ref = workspace_gci(model, data, orientations, scalar);
  if (ref.reachable_share == 0)
    ++cov.unreachable;
  else if (ref.reachable_share < 1)
    ++cov.partly_unreachable;
  if (ref.reachable_share > 0 && ref.link_clearance_deg == 0) ++cov.crossing;
  if (ref.link_clearance_deg > 0) ++cov.clear;
  for (SimdIsa isa : isas()) {
    EvalOptions opts;
    opts.simd = isa;
    const WorkspaceResult fast = workspace_gci(model, data, orientations, opts);
    const WorkspaceResult ordered = workspace_gci(model, data, orientations, opts, order);
    for (const WorkspaceResult* w : {&fast, &ordered}) {
      const std::string where = what + ", " + to_string(isa) + (w == &fast ? "" : ", ordered");
      EXPECT_EQ(w->samples, ref.samples) << where;
      EXPECT_EQ(w->reachable_share, ref.reachable_share) << where;
      EXPECT_EQ(w->link_clearance_deg, ref.link_clearance_deg) << where;
      EXPECT_LE(std::abs(w->gci - ref.gci), kRel * ref.gci)
          << where << ": " << w->gci << " vs " << ref.gci;
    }
    // The order changes nothing: the same sums in the same order, the same least clearance.
    EXPECT_EQ(ordered.gci, fast.gci) << what;
  }
}

TEST(Workspace, FastPathEqualsScalarPathOnRandomDesigns) {
  std::mt19937_64 rng(20261218);
  Coverage cov;
  // Sample counts: under one block, not a multiple of the block, and past a chunk (two chunks,
  // the second partial).
  const std::vector<std::size_t> counts = {7, 77, 500, kWorkspaceOrderChunk + 333};
  for (int k = 0; k < 40; ++k) {
    DesignParams p = test::random_design(rng);
    if (k % 4 == 0) p.mode = {1, 1, 1};  // the paper's working modes: mostly reachable
    p.link_layers = k % 3 == 0 ? LinkLayers::Nested : LinkLayers::Single;
    const Model model(p);
    const std::size_t n = counts[static_cast<std::size_t>(k) % counts.size()];
    const WorkspaceRegion r =
        region(uniform(rng, 5, 80), uniform(rng, 0, 90), k % 8 == 3 ? counts.back() : n);
    const auto orientations = workspace_orientations(r);
    expect_same(model, orientations, workspace_visit_order(orientations), cov,
                "design " + std::to_string(k));
  }
  // Dense samples of small regions: neighbours close to the orientation of the least clearance,
  // where a screen that excluded too much would drop it.
  for (int k = 0; k < 12; ++k) {
    DesignParams p = test::random_design(rng);
    p.mode = {1, 1, 1};
    const auto orientations =
        workspace_orientations(region(uniform(rng, 3, 15), uniform(rng, 3, 15), 3000));
    expect_same(Model(p), orientations, workspace_visit_order(orientations), cov,
                "dense " + std::to_string(k));
  }
  // The atlas of configs/atlas_alpha1_alpha2.json at a few points: its corners cross links and
  // leave orientations unreachable.
  DesignParams p = paper_design();
  p.radius = 0.15;
  for (double a1 : {60.0, 90.0, 120.0})
    for (double a2 : {60.0, 100.0, 120.0}) {
      p.alpha1 = a1 * kDeg;
      p.alpha2 = a2 * kDeg;
      const auto orientations = workspace_orientations(region(30, 30, 500));
      expect_same(Model(p), orientations, workspace_visit_order(orientations), cov,
                  "atlas " + std::to_string(a1) + ", " + std::to_string(a2));
    }
  // Arcs too short to reach the platform's axes anywhere in the region: nothing reachable.
  p = paper_design();
  p.alpha1 = p.alpha2 = 15 * kDeg;
  const auto orientations = workspace_orientations(region(30, 30, 100));
  expect_same(Model(p), orientations, workspace_visit_order(orientations), cov, "short arcs");
  // The cases were there (else the comparison proves less than it says).
  EXPECT_GT(cov.partly_unreachable, 3);
  EXPECT_GT(cov.unreachable, 0);
  EXPECT_GT(cov.crossing, 3);
  EXPECT_GT(cov.clear, 10);
}

TEST(Workspace, ScreenKeepsTheLeastClearanceInAClusterOfNearbyOrientations) {
  // Orientations within 1e-9 rad of one another: their clearances differ by about 1e-8 deg,
  // so a screen excluding what it cannot prove above the least keeps a wrong least (a bound
  // 1e-7 deg too optimistic, 100 times its margin, fails here).
  std::mt19937_64 rng(7);
  Coverage cov;
  for (int k = 0; k < 12; ++k) {
    DesignParams p = test::random_design(rng);
    p.mode = {1, 1, 1};
    const Model model(p);
    const auto centres = workspace_orientations(region(25, 25, 12));
    const Eigen::Matrix3d& R0 = centres[static_cast<std::size_t>(k)];
    std::vector<Eigen::Matrix3d> orientations;
    for (int j = 0; j < 300; ++j) {
      const Eigen::Vector3d axis = Eigen::Vector3d::Random().normalized();
      orientations.push_back(R0 * Eigen::AngleAxisd(uniform(rng, 0, 1e-9), axis).matrix());
    }
    expect_same(model, orientations, workspace_visit_order(orientations), cov,
                "cluster " + std::to_string(k));
  }
  EXPECT_GT(cov.clear, 6);
}

TEST(Workspace, FastPathEqualsScalarPathWithSingularAndNonFiniteOrientations) {
  // Orientations on a parallel singularity and near it (the kernel leaves those lanes to the
  // scalar path) and a NaN matrix, between regular ones, at every lane position of a block.
  const Model model(paper_design());
  const auto regular = workspace_orientations(region(40, 40, 64));
  std::vector<Eigen::Matrix3d> orientations;
  EvalOptions strict;
  strict.parallel_tol = strict.serial_tol = 0.2;  // many of them singular at these tolerances
  for (std::size_t k = 0; k < regular.size(); ++k) {
    orientations.push_back(regular[k]);
    if (k % 5 == 0)
      orientations.push_back(Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN()));
    if (k % 7 == 0) orientations.push_back(-regular[k]);  // improper (det -1)
  }
  for (const EvalOptions& base : {EvalOptions{}, strict}) {
    Data data(model);
    EvalOptions scalar = base;
    scalar.simd = SimdIsa::Scalar;
    const WorkspaceResult ref = workspace_gci(model, data, orientations, scalar);
    EXPECT_LT(ref.reachable_share, 1.0);
    EXPECT_GT(ref.reachable_share, 0.5);
    for (SimdIsa isa : isas()) {
      EvalOptions opts = base;
      opts.simd = isa;
      const WorkspaceResult w = workspace_gci(model, data, orientations, opts);
      EXPECT_EQ(w.reachable_share, ref.reachable_share) << to_string(isa);
      EXPECT_EQ(w.link_clearance_deg, ref.link_clearance_deg) << to_string(isa);
      EXPECT_LE(std::abs(w.gci - ref.gci), kRel * ref.gci) << to_string(isa);
    }
  }
}

TEST(Workspace, VisitOrderPermutesEachChunk) {
  const auto orientations = workspace_orientations(region(30, 30, 2 * kWorkspaceOrderChunk + 5));
  const std::vector<std::uint32_t> order = workspace_visit_order(orientations);
  ASSERT_EQ(order.size(), orientations.size());
  std::vector<char> seen(order.size(), 0);
  for (std::size_t k = 0; k < order.size(); ++k) {
    ASSERT_LT(order[k], order.size());
    EXPECT_EQ(order[k] / kWorkspaceOrderChunk, k / kWorkspaceOrderChunk) << k;
    EXPECT_FALSE(seen[order[k]]) << k;
    seen[order[k]] = 1;
  }
  // Consecutive orientations are nearer each other than in the Halton order (what the order is
  // for): the mean distance between neighbours, |R_k - R_k+1|_F.
  double halton = 0, visit = 0;
  for (std::size_t k = 0; k + 1 < kWorkspaceOrderChunk; ++k) {
    halton += (orientations[k] - orientations[k + 1]).norm();
    visit += (orientations[order[k]] - orientations[order[k + 1]]).norm();
  }
  EXPECT_LT(visit, 0.3 * halton);
  EXPECT_TRUE(workspace_visit_order({}).empty());
}

TEST(Workspace, RefusesAnOrderThatIsNotAPermutationWithinChunks) {
  const Model model(paper_design());
  Data data(model);
  const auto orientations = workspace_orientations(region(30, 30, kWorkspaceOrderChunk + 10));
  std::vector<std::uint32_t> order = workspace_visit_order(orientations);
  EXPECT_NO_THROW(workspace_gci(model, data, orientations, EvalOptions{}, order));
  auto refused = [&](std::vector<std::uint32_t> o) {
    try {
      workspace_gci(model, data, orientations, EvalOptions{}, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what()).find("visiting order") != std::string::npos;
    }
    return false;
  };
  EXPECT_TRUE(refused(std::vector<std::uint32_t>(order.begin(), order.end() - 1)));  // short
  std::vector<std::uint32_t> dup = order;
  dup[1] = dup[0];
  EXPECT_TRUE(refused(dup));
  std::vector<std::uint32_t> across = order;  // an index of the second chunk in the first
  std::swap(across[0], across[kWorkspaceOrderChunk]);
  EXPECT_TRUE(refused(across));
  std::vector<std::uint32_t> out = order;
  out.back() = static_cast<std::uint32_t>(orientations.size());
  EXPECT_TRUE(refused(out));
  EvalOptions scalar;  // the reference path checks it too
  scalar.simd = SimdIsa::Scalar;
  EXPECT_THROW(workspace_gci(model, data, orientations, scalar, dup), std::invalid_argument);
}

}  // namespace
}  // namespace spm

namespace spm {
namespace {

/// The parts of `orientations` cut every `step` orientations (a multiple of the chunk), added
/// in order.
WorkspaceResult in_parts(const Model& model, const std::vector<Eigen::Matrix3d>& orientations,
                         const EvalOptions& opts, std::size_t step,
                         const std::vector<std::uint32_t>& order = {}) {
  Data data(model);
  WorkspaceSum sum(orientations.size());
  for (std::size_t first = 0; first < orientations.size(); first += step)
    sum.add(workspace_gci_part(model, data, orientations, opts, first,
                               std::min(orientations.size(), first + step), order));
  return sum.result();
}

TEST(Workspace, PartsAddedInOrderGiveTheWholeResultExactly) {
  // Cut at every chunk, every two, and not at all, on every path: the same GCI to the last bit
  // (1/kappa summed one by one in the orientations' order, as workspace_gci sums them), the
  // same reachable share and least clearance (the screen of a part starts afresh, and excludes
  // only orientations that cannot be below the least so far).
  std::mt19937_64 rng(20261224);
  const std::size_t chunk = kWorkspaceOrderChunk;
  int partly = 0;
  for (int k = 0; k < 6; ++k) {
    DesignParams p = test::random_design(rng);
    if (k % 2 == 0) p.mode = {1, 1, 1};
    const Model model(p);
    const auto orientations = workspace_orientations(
        region(uniform(rng, 20, 80), uniform(rng, 0, 90), 3 * chunk + 123 * (k + 1)));
    const auto order = workspace_visit_order(orientations);
    std::vector<SimdIsa> all = isas();
    all.push_back(SimdIsa::Scalar);
    for (SimdIsa isa : all) {
      EvalOptions opts;
      opts.simd = isa;
      Data data(model);
      const WorkspaceResult whole = workspace_gci(model, data, orientations, opts, order);
      partly += whole.reachable_share > 0 && whole.reachable_share < 1 ? 1 : 0;
      for (std::size_t step : {chunk, 2 * chunk, orientations.size()}) {
        const WorkspaceResult parts = in_parts(model, orientations, opts, step, order);
        const std::string what = "design " + std::to_string(k) + ", " + to_string(isa) +
                                 ", parts of " + std::to_string(step);
        EXPECT_EQ(parts.samples, whole.samples) << what;
        EXPECT_EQ(parts.gci, whole.gci) << what;
        EXPECT_EQ(parts.reachable_share, whole.reachable_share) << what;
        EXPECT_EQ(parts.link_clearance_deg, whole.link_clearance_deg) << what;
      }
    }
  }
  EXPECT_GT(partly, 0) << "no design left part of its workspace unreachable";
}

TEST(Workspace, OrientationsOfARangeAreThoseOfTheWholeSequence) {
  const WorkspaceRegion r = region(40, 60, 5000);
  const auto all = workspace_orientations(r);
  for (auto [first, last] : {std::pair<std::size_t, std::size_t>{0, 5000},
                             {0, 1},
                             {4096, 5000},
                             {1234, 2345},
                             {4999, 9000},
                             {6000, 7000}}) {
    const auto part = workspace_orientations(r, first, last);
    ASSERT_EQ(part.size(), std::min<std::size_t>(last, 5000) - std::min<std::size_t>(first, 5000))
        << first << ", " << last;
    for (std::size_t k = 0; k < part.size(); ++k)
      ASSERT_TRUE(part[k] == all[first + k]) << "orientation " << first + k;  // bit for bit
  }
}

TEST(Workspace, PartsMustBeWholeChunksAddedInOrder) {
  const Model model(paper_design());
  Data data(model);
  const auto orientations = workspace_orientations(region(30, 30, kWorkspaceOrderChunk + 10));
  const EvalOptions opts;
  const std::size_t n = orientations.size();
  EXPECT_THROW(workspace_gci_part(model, data, orientations, opts, 1, n), std::invalid_argument);
  EXPECT_THROW(workspace_gci_part(model, data, orientations, opts, 0, 100), std::invalid_argument);
  EXPECT_THROW(workspace_gci_part(model, data, orientations, opts, 0, n + 1),
               std::invalid_argument);
  WorkspaceSum sum(n);
  const WorkspacePart second =
      workspace_gci_part(model, data, orientations, opts, kWorkspaceOrderChunk, n);
  EXPECT_THROW(sum.add(second), std::invalid_argument);  // not the first part
  EXPECT_THROW((void)sum.result(), std::logic_error);    // nothing added
  sum.add(workspace_gci_part(model, data, orientations, opts, 0, kWorkspaceOrderChunk));
  sum.add(second);
  EXPECT_EQ(sum.result().gci, workspace_gci(model, data, orientations, opts).gci);
}

}  // namespace
}  // namespace spm
