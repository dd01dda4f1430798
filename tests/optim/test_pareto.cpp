// Dominance, non-dominated filtering, hypervolume, spacing, knee, largest gap and holes against
// hand-computed cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>

#include "spm/optim/pareto.hpp"

namespace spm::optim {
namespace {

TEST(Pareto, DominanceAndTheNonDominatedSetWithDuplicatesRemoved) {
  EXPECT_TRUE(dominates({1, 2}, {2, 2}));
  EXPECT_FALSE(dominates({1, 2}, {1, 2}));
  EXPECT_FALSE(dominates({1, 3}, {2, 2}));
  const std::vector<ObjectiveVector> f = {{1, 3}, {2, 2},   {2, 2},   {3, 3},
                                          {3, 1}, {0.5, 5}, {NAN, 0}, {2.5, 2}};
  // (3,3) dominated by (2,2); the second (2,2) a duplicate; (2.5,2) dominated by (2,2); NaN
  // skipped.
  EXPECT_EQ(non_dominated(f), (std::vector<std::size_t>{0, 1, 4, 5}));
  // Three objectives.
  const std::vector<ObjectiveVector> g = {{1, 1, 1}, {0, 2, 2}, {1, 1, 2}, {2, 0, 0}};
  EXPECT_EQ(non_dominated(g), (std::vector<std::size_t>{0, 1, 3}));
}

TEST(Pareto, NonDominatedEqualsTheDefinitionOnRandomSets) {
  // The definition, pair by pair: kept when finite, dominated by no finite point and equal to no
  // earlier finite point. Coordinates on a coarse grid so that ties and duplicates are common.
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> grid(0, 6), size(0, 60);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t m = trial % 2 ? 3 : 2;
    std::vector<ObjectiveVector> f(static_cast<std::size_t>(size(rng)));
    for (auto& p : f) {
      p.resize(m);
      for (double& v : p) v = grid(rng) == 0 ? std::nan("") : static_cast<double>(grid(rng));
    }
    auto finite = [](const ObjectiveVector& p) {
      return std::all_of(p.begin(), p.end(), [](double v) { return std::isfinite(v); });
    };
    std::vector<std::size_t> expected;
    for (std::size_t i = 0; i < f.size(); ++i) {
      bool keep = finite(f[i]);
      for (std::size_t j = 0; j < f.size() && keep; ++j)
        if (j != i && finite(f[j]) && (dominates(f[j], f[i]) || (j < i && f[j] == f[i])))
          keep = false;
      if (keep) expected.push_back(i);
    }
    EXPECT_EQ(non_dominated(f), expected) << "trial " << trial;
  }
}

/// True if libpagmo is mapped into this process.
bool pagmo_loaded() {
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);)
    if (line.find("libpagmo") != std::string::npos) return true;
  return false;
}

TEST(Pareto, PagmoIsLoadedOnlyWhenFirstNeeded) {
  // pagmo costs a process about 60 ms at start (optim/src/pagmo_module.hpp): a process that never
  // asks for a hypervolume or NSGA-II does not load it. In a fresh process (the death test's
  // style "threadsafe" runs this test alone in a new one): not mapped until the first
  // hypervolume, then mapped, and that hypervolume right.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        if (pagmo_loaded()) std::_Exit(1);
        if (hypervolume({{1, 1}}, {2, 3}) != 2.0) std::_Exit(2);
        std::_Exit(pagmo_loaded() ? 0 : 3);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(Pareto, HypervolumeOfHandComputedCases) {
  // Staircase (1,3), (2,2), (3,1) under (4,4): 3*1 + 2*1 + 1*1 = 6.
  EXPECT_DOUBLE_EQ(hypervolume({{1, 3}, {2, 2}, {3, 1}}, {4, 4}), 6.0);
  // A dominated point and one outside the reference box add nothing.
  EXPECT_DOUBLE_EQ(hypervolume({{1, 3}, {2, 2}, {3, 1}, {3, 3}, {5, 0}}, {4, 4}), 6.0);
  // Three objectives: boxes [1,2]x[1,3]x[1,4] = 6 and [0,2]x[2,3]x[0,4] = 8, overlap
  // [1,2]x[2,3]x[1,4] = 3.
  EXPECT_DOUBLE_EQ(hypervolume({{1, 1, 1}, {0, 2, 0}}, {2, 3, 4}), 6.0 + 8.0 - 3.0);
  EXPECT_EQ(hypervolume({}, {1, 1}), 0.0);
  // Monte Carlo check of a random 2-D front (tolerance: 4 standard errors of 200000 samples).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<ObjectiveVector> pts;
  for (int k = 0; k < 30; ++k) {
    const double a = u(rng);
    pts.push_back({a, 1 - std::sqrt(a) + 0.1 * u(rng)});
  }
  const ObjectiveVector ref{1.2, 1.3};
  const double hv = hypervolume(pts, ref);
  int in = 0;
  const int N = 200000;
  for (int k = 0; k < N; ++k) {
    const ObjectiveVector q{u(rng) * 1.2, u(rng) * 1.3};
    for (const auto& p : pts)
      if (p[0] <= q[0] && p[1] <= q[1]) {
        ++in;
        break;
      }
  }
  const double p = static_cast<double>(in) / N, box = 1.2 * 1.3;
  EXPECT_NEAR(hv, p * box, 4 * std::sqrt(p * (1 - p) / N) * box);
}

TEST(Pareto, PaddedNadirSpacingAndKnee) {
  const std::vector<ObjectiveVector> f = {{0, 10}, {1, 4}, {2, 2}, {6, 0}};
  EXPECT_EQ(padded_nadir(f), (ObjectiveVector{6.6, 11.0}));
  // Evenly spaced points on a line: every nearest-neighbour distance equal, spacing 0.
  EXPECT_NEAR(spacing({{0, 3}, {1, 2}, {2, 1}, {3, 0}}), 0.0, 1e-15);
  EXPECT_GT(spacing({{0, 3}, {0.1, 2.9}, {2, 1}, {3, 0}}), 0.1);
  // The knee of a convex front is its most bulging point: (1, 4) normalized is (1/6, 0.4),
  // (2, 2) is (1/3, 0.2); distances to x + y = 1: (1 - 0.5667)/sqrt2 and (1 - 0.5333)/sqrt2.
  EXPECT_EQ(knee(f), 2u);
  EXPECT_EQ(knee({{0, 1, 1}, {1, 0, 1}, {1, 1, 0}, {0.2, 0.2, 0.2}}), 3u);
}

/// Points i = 0..n on the line f = (i, 2 (n - i)): normalized by lo = 0, hi = (n, 2 n) they lie
/// 1/n apart in each objective, sqrt(2)/n apart.
std::vector<ObjectiveVector> line_front(int n) {
  std::vector<ObjectiveVector> f;
  for (int i = 0; i <= n; ++i) f.push_back({double(i), 2.0 * (n - i)});
  return f;
}

TEST(Pareto, LargestGapOfTwoObjectivesIsBetweenTheNeighboursOfARemovedPoint) {
  // 0..10 without 4, in shuffled order: the gap is between 3 and 5, 2 steps of sqrt(2)/10.
  std::vector<ObjectiveVector> f = line_front(10);
  f.erase(f.begin() + 4);
  std::mt19937 rng(7);
  std::shuffle(f.begin(), f.end(), rng);
  const auto at = [&](double x) {
    return std::size_t(std::find_if(f.begin(), f.end(), [&](const auto& p) { return p[0] == x; }) -
                       f.begin());
  };
  auto g = largest_gap(f, {0, 0}, {10, 20});
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->distance, 2 * std::sqrt(2.0) / 10, 1e-15);
  EXPECT_EQ(g->a, at(3));
  EXPECT_EQ(g->b, at(5));
  // Another normalization (a wider reference front): twice the ranges, half the distance.
  g = largest_gap(f, {-10, 0}, {10, 40});
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->distance, std::sqrt(2.0) / 10, 1e-15);
  // Non-finite points are skipped; fewer than two points have no gap.
  f.push_back({NAN, 1});
  EXPECT_NEAR(largest_gap(f, {0, 0}, {10, 20})->distance, 2 * std::sqrt(2.0) / 10, 1e-15);
  EXPECT_FALSE(largest_gap({{1, 2}}, {0, 0}, {1, 1}));
  EXPECT_FALSE(largest_gap({}, {0, 0}, {1, 1}));
  EXPECT_FALSE(largest_gap({{1, 2}, {INFINITY, 0}}, {0, 0}, {1, 1}));
  // Two points: their distance; a zero range counts as 1.
  EXPECT_NEAR(largest_gap({{0, 5}, {3, 5}}, {0, 5}, {3, 5})->distance, 1.0, 1e-15);
}

TEST(Pareto, LargestGapOfThreeObjectivesIsTheLargestNearestNeighbourDistance) {
  // The lattice (i, j, 10 - i - j) / 10 with i <= 5 on the plane x + y + z = 1 (every point
  // sqrt(2)/10 from its nearest) and the isolated vertex (1, 0, 0), nearest to (0.5, 0.2, 0.3)
  // and (0.5, 0.3, 0.2): sqrt(0.25 + 0.04 + 0.09). Objectives scaled by 1, 3 and 100.
  std::vector<ObjectiveVector> f;
  for (int i = 0; i <= 5; ++i)
    for (int j = 0; i + j <= 10; ++j)
      f.push_back({i / 10.0, 3 * j / 10.0, 100 * (10 - i - j) / 10.0});
  f.insert(f.begin() + 7, ObjectiveVector{1, 0, 0});
  const auto g = largest_gap(f, {0, 0, 0}, {1, 3, 100});
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->distance, std::sqrt(0.38), 1e-14);
  EXPECT_EQ(g->a, 7u);
  EXPECT_NEAR(f[g->b][0], 0.5, 1e-15);
  EXPECT_TRUE(std::abs(f[g->b][1] - 0.6) < 1e-12 || std::abs(f[g->b][1] - 0.9) < 1e-12)
      << f[g->b][1];
  // Without the vertex: the lattice spacing.
  f.erase(f.begin() + 7);
  EXPECT_NEAR(largest_gap(f, {0, 0, 0}, {1, 3, 100})->distance, std::sqrt(2.0) / 10, 1e-14);
}

TEST(Pareto, FrontHolesAreTheMergedPointsFartherThanTheThresholdFromTheMethodsFront) {
  // Merged: 0..20 on the line, sqrt(2)/20 apart normalized. The method has 0..10: point i > 10
  // lies (i - 10) sqrt(2)/20 from it, above 0.1 for i >= 12 (9 points), at most sqrt(2)/2.
  const std::vector<ObjectiveVector> merged = line_front(20);
  const std::vector<ObjectiveVector> half(merged.begin(), merged.begin() + 11);
  const ObjectiveVector lo = {0, 0}, hi = {20, 40};
  FrontHoles h = front_holes(half, merged, lo, hi, 0.1);
  EXPECT_EQ(h.count, 9u);
  EXPECT_NEAR(h.largest_distance, std::sqrt(2.0) / 2, 1e-15);
  EXPECT_EQ(h.lo, (ObjectiveVector{12, 0}));
  EXPECT_EQ(h.hi, (ObjectiveVector{20, 16}));
  ASSERT_EQ(h.points.size(), 9u);
  EXPECT_EQ(h.points.front(), 12u);
  EXPECT_EQ(h.points.back(), 20u);
  // All of them, or every other one (each missing point sqrt(2)/20 < 0.1 from one it has): none.
  h = front_holes(merged, merged, lo, hi, 0.1);
  EXPECT_EQ(h.count, 0u);
  EXPECT_EQ(h.largest_distance, 0.0);
  EXPECT_TRUE(h.lo.empty());
  std::vector<ObjectiveVector> every_other;
  for (std::size_t i = 0; i < merged.size(); i += 2) every_other.push_back(merged[i]);
  EXPECT_EQ(front_holes(every_other, merged, lo, hi, 0.1).count, 0u);
  // ... but with a threshold below sqrt(2)/20 the 10 odd points are holes.
  EXPECT_EQ(front_holes(every_other, merged, lo, hi, 0.07).count, 10u);
  // An empty method front misses everything, infinitely far.
  h = front_holes({}, merged, lo, hi, 0.1);
  EXPECT_EQ(h.count, merged.size());
  EXPECT_TRUE(std::isinf(h.largest_distance));
}

}  // namespace
}  // namespace spm::optim
