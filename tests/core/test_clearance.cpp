// Link interference (docs/CONVENTIONS.md section 9): the closed-form distance between two
// great-circle arcs against dense sampling of both arcs and on crafted cases (crossing, touching,
// on one great circle, nearly so); the pairs each layer mode checks; the trajectory metric
// link_clearance_deg against a direct pass over the samples; its per-sample design duals (the
// epigraph rows of a gradient solver) against central differences.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "../test_util.hpp"
#include "spm/clearance.hpp"
#include "spm/euler.hpp"
#include "spm/evaluate.hpp"
#include "spm/gradient.hpp"
#include "spm/metric_table.hpp"
#include "spm/paper.hpp"
#include "spm/workspace.hpp"

namespace spm {
namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;
constexpr double kRadToDeg = 180.0 / kPi;

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  for (;;) {
    const Vec3 v(n(rng), n(rng), n(rng));
    if (v.norm() > 1e-3) return v.normalized();
  }
}

/// The arc from `a` turning by `angle` towards the unit tangent `dir` (normal to a).
Vec3 along(const Vec3& a, const Vec3& dir, double angle) {
  return std::cos(angle) * a + std::sin(angle) * dir;
}

/// A random arc of angle in [lo, hi] starting at `a`.
std::pair<Vec3, Vec3> random_arc_from(std::mt19937_64& rng, const Vec3& a, double lo, double hi) {
  const Vec3 r = random_unit(rng);
  const Vec3 t = (r - r.dot(a) * a).normalized();
  return {a, along(a, t, test::uniform(rng, lo, hi))};
}

/// Dense sampling of both arcs: N equally spaced points on each (ends included), the smallest
/// angle over the N^2 pairs (the nearest pair found by the largest dot product, its angle by
/// atan2). An upper bound of the true distance, above it by at most (h_a + h_b) / 2, h = arc
/// angle / (N - 1): each closest point has a sample within h / 2.
struct Sampled {
  double angle;
  double resolution;  ///< (h_a + h_b) / 2
};
Sampled sampled_distance(const GreatArc& A, const GreatArc& B, int N) {
  auto points = [N](const GreatArc& X, std::vector<double>& x, std::vector<double>& y,
                    std::vector<double>& z) {
    const double theta = std::atan2(X.a.cross(X.b).norm(), X.a.dot(X.b));
    const Vec3 t = X.n.cross(X.a);
    x.resize(N);
    y.resize(N);
    z.resize(N);
    for (int k = 0; k < N; ++k) {
      const Vec3 p = along(X.a, t, theta * k / (N - 1));
      x[k] = p[0];
      y[k] = p[1];
      z[k] = p[2];
    }
    return theta / (N - 1);
  };
  std::vector<double> ax, ay, az, bx, by, bz;
  const double ha = points(A, ax, ay, az), hb = points(B, bx, by, bz);
  double best = -2;
  int bi = 0, bj = 0;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) {
      const double d = ax[i] * bx[j] + ay[i] * by[j] + az[i] * bz[j];
      if (d > best) {
        best = d;
        bi = i;
        bj = j;
      }
    }
  const Vec3 p(ax[bi], ay[bi], az[bi]), q(bx[bj], by[bj], bz[bj]);
  return {std::atan2(p.cross(q).norm(), p.dot(q)), 0.5 * (ha + hb)};
}

/// The closed form against 2000 x 2000 samples: sampled - 1e-12 <= exact <= sampled, and
/// sampled <= exact + (h_a + h_b) / 2 + 1e-12 (h <= pi / 1999 = 1.6e-3 rad). Also the closest
/// points: on their arcs, and their angle is the distance.
void expect_matches_sampling(const GreatArc& A, const GreatArc& B, const char* what) {
  const ArcDistance r = arc_distance(A, B);
  const Sampled s = sampled_distance(A, B, 2000);
  EXPECT_LE(r.angle, s.angle + 1e-12) << what;
  EXPECT_LE(s.angle, r.angle + s.resolution + 1e-12) << what;
  EXPECT_GE(r.angle, 0) << what;
  EXPECT_NEAR(std::atan2(r.on_a.cross(r.on_b).norm(), r.on_a.dot(r.on_b)), r.angle, 1e-12) << what;
  for (const auto& [p, X] : {std::pair{r.on_a, &A}, std::pair{r.on_b, &B}}) {
    EXPECT_NEAR(p.norm(), 1, 1e-14) << what;
    EXPECT_LT(std::abs(p.dot(X->n)), 1e-12) << what;
    // Within the arc: its angles to the ends add up to the arc's angle.
    const double to_a = std::atan2(p.cross(X->a).norm(), p.dot(X->a));
    const double to_b = std::atan2(p.cross(X->b).norm(), p.dot(X->b));
    const double arc = std::atan2(X->a.cross(X->b).norm(), X->a.dot(X->b));
    EXPECT_NEAR(to_a + to_b, arc, 1e-9) << what;
  }
}

TEST(Clearance, ArcDistanceMatchesDenseSamplingOnRandomArcs) {
  std::mt19937_64 rng(2029);
  std::set<ArcDistanceCase> seen;
  for (int n = 0; n < 120; ++n) {
    const auto [a0, a1] = random_arc_from(rng, random_unit(rng), 0.02, kPi - 0.02);
    const GreatArc A = GreatArc::through(a0, a1);
    // Half of them independent, half starting near a point of A (close approaches).
    Vec3 start = random_unit(rng);
    if (n % 2) {
      const Vec3 on = along(a0, A.n.cross(a0), test::uniform(rng, 0, 1) * std::acos(a0.dot(a1)));
      start = (on + 0.3 * random_unit(rng)).normalized();
    }
    const auto [b0, b1] = random_arc_from(rng, start, 0.02, kPi - 0.02);
    const GreatArc B = GreatArc::through(b0, b1);
    expect_matches_sampling(A, B, "random pair");
    seen.insert(arc_distance(A, B).kind);
  }
  EXPECT_EQ(seen.size(), 3u);  // every case met
}

TEST(Clearance, CraftedCasesCrossingTouchingCoplanarNearlyParallel) {
  const Vec3 x = Vec3::UnitX(), y = Vec3::UnitY(), z = Vec3::UnitZ();
  // On the equator: the point at longitude t.
  auto eq = [](double t) { return Vec3(std::cos(t), std::sin(t), 0); };
  const GreatArc A = GreatArc::through(eq(0), eq(1));
  {  // A meridian arc through the equator at longitude 0.5: exactly 0, a crossing.
    const Vec3 lo = Vec3(std::cos(0.5), std::sin(0.5), -0.4).normalized();
    const Vec3 hi = Vec3(std::cos(0.5), std::sin(0.5), 0.7).normalized();
    const ArcDistance r = arc_distance(A, GreatArc::through(lo, hi));
    EXPECT_EQ(r.angle, 0.0);
    EXPECT_EQ(r.kind, ArcDistanceCase::Crossing);
    EXPECT_NEAR((r.on_a - eq(0.5)).norm(), 0, 1e-15);
    expect_matches_sampling(A, GreatArc::through(lo, hi), "crossing");
    // The same meridian stopped short of the equator: the gap is its end's latitude.
    const Vec3 short_lo = Vec3(std::cos(0.5), std::sin(0.5), 0.2).normalized();
    const ArcDistance s = arc_distance(A, GreatArc::through(short_lo, hi));
    EXPECT_NEAR(s.angle, std::asin(short_lo.z()), 1e-15);
    EXPECT_EQ(s.kind, ArcDistanceCase::PointToInterior);
    EXPECT_EQ(s.from, 2);
  }
  {  // Touching at an end: B starts where A ends, on another great circle.
    const GreatArc B = GreatArc::through(eq(1), Vec3(0.1, 0.3, 0.9).normalized());
    EXPECT_LE(arc_distance(A, B).angle, 1e-15);
    EXPECT_LE(arc_distance(B, A).angle, 1e-15);
    // A T: B starts inside A.
    const GreatArc T = GreatArc::through(eq(0.3), Vec3(0.2, 0.1, 0.8).normalized());
    EXPECT_LE(arc_distance(A, T).angle, 1e-15);
    expect_matches_sampling(A, T, "T junction");
  }
  {  // One great circle: overlapping, one inside the other, disjoint (either direction).
    EXPECT_LE(arc_distance(A, GreatArc::through(eq(0.5), eq(1.5))).angle, 1e-15);
    EXPECT_LE(arc_distance(A, GreatArc::through(eq(0.2), eq(0.6))).angle, 1e-15);
    EXPECT_LE(arc_distance(GreatArc::through(eq(0.2), eq(0.6)), A).angle, 1e-15);
    EXPECT_LE(arc_distance(A, GreatArc::through(eq(1.5), eq(0.5))).angle, 1e-15);
    const ArcDistance gap = arc_distance(A, GreatArc::through(eq(1.5), eq(2.5)));
    EXPECT_NEAR(gap.angle, 0.5, 1e-15);
    EXPECT_EQ(gap.kind, ArcDistanceCase::PointToEndpoint);
    EXPECT_NEAR(arc_distance(A, GreatArc::through(eq(2.5), eq(1.5))).angle, 0.5, 1e-15);
    // The gap the other way round the circle: A from 0 to 1, B from 3 to 5.5 (gap 0.78).
    EXPECT_NEAR(arc_distance(A, GreatArc::through(eq(3), eq(5.5))).angle, 2 * kPi - 5.5, 1e-14);
    expect_matches_sampling(A, GreatArc::through(eq(1.5), eq(2.5)), "coplanar disjoint");
    expect_matches_sampling(A, GreatArc::through(eq(0.5), eq(1.5)), "coplanar overlapping");
  }
  {  // The arcs' circles tilted by eps about x (they meet at +-x, outside both arcs).
    for (const double eps : {1e-9, 1e-14}) {
      const Eigen::Matrix3d R = Eigen::AngleAxisd(eps, x).toRotationMatrix();
      // Overlapping in longitude: B's start hangs sin(0.5) sin(eps) above A.
      const ArcDistance over = arc_distance(A, GreatArc::through(R * eq(0.5), R * eq(1.5)));
      EXPECT_NEAR(over.angle, std::asin(std::sin(0.5) * std::sin(eps)), eps * 1e-3 + 1e-16) << eps;
      // Disjoint: the gap along the circle, to within the tilt.
      const ArcDistance gap = arc_distance(A, GreatArc::through(R * eq(1.5), R * eq(2.5)));
      EXPECT_NEAR(gap.angle, 0.5, 2 * eps + 1e-15) << eps;
      // Crossing at the meeting point x, inside both arcs: exactly 0 (above kCoplanarSin).
      const ArcDistance cross = arc_distance(GreatArc::through(eq(-0.5), eq(0.5)),
                                             GreatArc::through(R * eq(-0.2), R * eq(0.4)));
      if (eps > kCoplanarSin) {
        EXPECT_EQ(cross.angle, 0.0);
        EXPECT_EQ(cross.kind, ArcDistanceCase::Crossing);
      } else {
        EXPECT_LE(cross.angle, eps);  // the tilt: the endpoints hang ~eps off the other arc
      }
    }
  }
  {  // Poles of each other's circles as endpoints (x of B's, z of A's): every candidate is
     // pi/2 or more away, and so are the arcs.
    const ArcDistance r = arc_distance(A, GreatArc::through(z, Vec3(0, -1, 1).normalized()));
    EXPECT_NEAR(r.angle, kPi / 2, 1e-15);
    expect_matches_sampling(A, GreatArc::through(z, Vec3(0, -1, 1).normalized()), "poles");
    expect_matches_sampling(A, GreatArc::through(z, Vec3(-1, -1, 1).normalized()), "pole");
    expect_matches_sampling(A, GreatArc::through(y, Vec3(-1, 0, 1).normalized()), "pole");
  }
}

TEST(Clearance, SymmetricInItsArgumentsAndZeroExactlyWhereArcsCross) {
  std::mt19937_64 rng(77);
  int crossings = 0;
  for (int n = 0; n < 2000; ++n) {
    const auto [a0, a1] = random_arc_from(rng, random_unit(rng), 0.01, kPi - 0.01);
    const auto [b0, b1] = random_arc_from(rng, random_unit(rng), 0.01, kPi - 0.01);
    const double d = arc_distance(a0, a1, b0, b1).angle;
    for (const double e : {arc_distance(b0, b1, a0, a1).angle, arc_distance(a1, a0, b0, b1).angle,
                           arc_distance(a0, a1, b1, b0).angle, arc_distance(b1, b0, a1, a0).angle})
      EXPECT_NEAR(e, d, 1e-15);
    // Two arcs through a common point X, each with X at least 0.02 rad inside it: exactly 0.
    const Vec3 X = random_unit(rng);
    auto through_x = [&](double& lead) {
      const auto [p, q] = random_arc_from(rng, X, 0.05, kPi - 0.05);
      const double theta = std::acos(std::clamp(p.dot(q), -1.0, 1.0));
      lead = test::uniform(rng, 0.02, theta - 0.02);
      const Vec3 t = (q - q.dot(X) * X).normalized();
      // The arc of angle theta through X, X at `lead` from its start.
      return std::pair{along(X, t, -lead), along(X, t, theta - lead)};
    };
    double la = 0, lb = 0;
    const auto [c0, c1] = through_x(la);
    const auto [e0, e1] = through_x(lb);
    const ArcDistance r = arc_distance(c0, c1, e0, e1);
    if (std::abs(GreatArc::through(c0, c1).n.cross(GreatArc::through(e0, e1).n).norm()) < 1e-6)
      continue;  // (nearly) one great circle: crossing points not well defined
    ++crossings;
    EXPECT_EQ(r.angle, 0.0);
    EXPECT_EQ(r.kind, ArcDistanceCase::Crossing);
    EXPECT_LT((r.on_a - X).norm(), 1e-9);
  }
  EXPECT_GT(crossings, 1900);
}

// ---- Per sample ----

/// The Agile-Eye-like design: alpha1 = alpha2 = 90 deg, beta = gamma = acos(1/sqrt3) (three
/// mutually orthogonal base axes, and platform axes).
DesignParams agile_eye(LinkLayers layers) {
  DesignParams p = paper_design();
  p.alpha1 = p.alpha2 = kPi / 2;
  p.beta = p.gamma = std::acos(1 / std::sqrt(3.0));
  p.link_layers = layers;
  return p;
}

TEST(Clearance, SingleChecksEveryPairOfTwoLegsNestedOnlyTheSameKind) {
  const auto single = checked_link_pairs(LinkLayers::Single);
  const auto nested = checked_link_pairs(LinkLayers::Nested);
  ASSERT_EQ(single.size(), 12u);
  ASSERT_EQ(nested.size(), 6u);
  std::set<std::pair<int, int>> all, same;
  for (int a = 0; a < kLinks; ++a)
    for (int b = a + 1; b < kLinks; ++b)
      if (link_leg(a) != link_leg(b)) {
        all.insert({a, b});
        if (is_distal(a) == is_distal(b)) same.insert({a, b});
      }
  std::set<std::pair<int, int>> s, n;
  for (const LinkPair& p : single) EXPECT_TRUE(s.insert({p.a, p.b}).second);
  for (const LinkPair& p : nested) EXPECT_TRUE(n.insert({p.a, p.b}).second);
  EXPECT_EQ(s, all);
  EXPECT_EQ(n, same);
  EXPECT_STREQ(link_name(proximal_link(0)), "proximal 1");
  EXPECT_STREQ(link_name(distal_link(2)), "distal 3");
  EXPECT_STREQ(link_name(-1), "none");
}

/// link_clearance against the arcs themselves: the minimum of arc_distance over the checked
/// pairs, and (N x N samples of every pair) against sampling.
int ties = 0;  // per-sample checks where the pair named differs from the direct pass's (a tie)
void expect_per_sample_clearance(const Model& model, const Data& data, int N) {
  std::array<GreatArc, kLinks> arcs;
  link_arcs(model, data, arcs);
  for (int i = 0; i < 3; ++i) {  // the arcs are the links': u -> w -> v, angles alpha1, alpha2
    EXPECT_NEAR(std::acos(arcs[proximal_link(i)].a.dot(arcs[proximal_link(i)].b)),
                model.params().alpha1, 1e-7);
    EXPECT_NEAR(std::acos(arcs[distal_link(i)].a.dot(arcs[distal_link(i)].b)),
                model.params().alpha2, 1e-7);
  }
  const LinkClearance c = link_clearance(model, data);
  double direct = 1e300, sampled = 1e300, resolution = 0;
  int a = -1, b = -1;
  for (const LinkPair& p : checked_link_pairs(model.params().link_layers)) {
    const double d = arc_distance(arcs[p.a], arcs[p.b]).angle;
    if (d < direct) {
      direct = d;
      a = p.a;
      b = p.b;
    }
    if (N > 0) {
      const Sampled s = sampled_distance(arcs[p.a], arcs[p.b], N);
      sampled = std::min(sampled, s.angle);
      resolution = std::max(resolution, s.resolution);
    }
  }
  EXPECT_NEAR(c.angle, direct, 1e-15);
  EXPECT_EQ(c.degrees(), c.angle * kRadToDeg);
  // The pair named is a checked pair at that distance: the direct pass's, or one tied with it
  // to rounding (a symmetric pose: the platform's axes equally far apart).
  bool checked = false;
  for (const LinkPair& p : checked_link_pairs(model.params().link_layers))
    checked = checked || (p.a == c.link_a && p.b == c.link_b);
  EXPECT_TRUE(checked) << link_name(c.link_a) << " - " << link_name(c.link_b);
  if (checked) {
    EXPECT_NEAR(arc_distance(arcs[static_cast<std::size_t>(c.link_a)],
                             arcs[static_cast<std::size_t>(c.link_b)])
                    .angle,
                c.angle, 1e-15);
  }
  if (c.link_a != a || c.link_b != b) ++ties;
  if (N > 0) {
    EXPECT_LE(c.angle, sampled + 1e-12);
    EXPECT_LE(sampled, c.angle + resolution + 1e-12);
  }
}

TEST(Clearance, PerSampleOnTheAgileEyeLikeDesignNestedAtLeastSingle) {
  std::mt19937_64 rng(5);
  int poses = 0;
  for (int n = 0; n < 60; ++n) {
    // The home pose first, then poses within 0.5 rad of it (where the IK has a root).
    const Eigen::Matrix3d R = n == 0
                                  ? Eigen::Matrix3d::Identity()
                                  : test::expmap(0.5 * test::uniform(rng, 0, 1) * random_unit(rng));
    {
      const Model model(agile_eye(LinkLayers::Single));
      Data data(model);
      if (inverse_kinematics_axes(model, data, R) != KinStatus::Ok) continue;
    }
    ++poses;
    double value[2];
    for (const LinkLayers layers : {LinkLayers::Single, LinkLayers::Nested}) {
      const Model model(agile_eye(layers));
      Data data(model);
      ASSERT_EQ(inverse_kinematics_axes(model, data, R), KinStatus::Ok);
      expect_per_sample_clearance(model, data, n < 3 ? 1000 : 0);
      const LinkClearance c = link_clearance(model, data);
      value[layers == LinkLayers::Nested] = c.angle;
      if (layers == LinkLayers::Nested) {
        EXPECT_EQ(is_distal(c.link_a), is_distal(c.link_b));
      }
      if (n == 0) {
        // At home the twelve pairs are all 45 deg apart (the design's symmetry; checked against
        // sampling above).
        std::array<GreatArc, kLinks> arcs;
        link_arcs(model, data, arcs);
        for (const LinkPair& p : kLinkPairs)
          EXPECT_NEAR(arc_distance(arcs[p.a], arcs[p.b]).angle * kRadToDeg, 45.0, 1e-12);
        EXPECT_NEAR(c.degrees(), 45.0, 1e-12);
      }
    }
    // Nested checks a subset of the pairs: never smaller.
    EXPECT_GE(value[1], value[0]);
  }
  EXPECT_GT(poses, 40);
}

TEST(Clearance, PerSampleOnRandomDesignsAndPoses) {
  // Random designs and poses: links that cross (clearance exactly 0) among them.
  std::mt19937_64 rng(31);
  std::set<ArcDistanceCase> seen;
  ties = 0;
  for (int n = 0; n < 300; ++n) {
    test::RegularCase c = test::random_regular_case(rng);
    for (const LinkLayers layers : {LinkLayers::Single, LinkLayers::Nested}) {
      DesignParams p = c.p;
      p.link_layers = layers;
      const Model model(p);
      Data data(model);
      ASSERT_EQ(inverse_kinematics_axes(model, data, c.Rp), KinStatus::Ok);
      expect_per_sample_clearance(model, data, n < 4 ? 600 : 0);
      const LinkClearance lc = link_clearance(model, data);
      seen.insert(lc.kind);
      if (lc.kind == ArcDistanceCase::Crossing) {
        EXPECT_EQ(lc.angle, 0.0);
      }
    }
  }
  EXPECT_EQ(seen.size(), 3u);
  EXPECT_LT(ties, 10);
}

// ---- The metric ----

Model with_layers(DesignParams p, LinkLayers layers) {
  p.link_layers = layers;
  return Model(p);
}

TEST(Clearance, MetricIsTheSmallestPerSampleClearanceAndSaysWhere) {
  const auto samples = sample(HarmonicTrajectory::paper(), paper_time_grid());
  double metric[2];
  for (const LinkLayers layers : {LinkLayers::Single, LinkLayers::Nested}) {
    const Model model = with_layers(paper_design(), layers);
    Data data(model), d(model);
    TimeSeries s;
    EvalOptions reference;  // the scalar path: bit for bit the per-sample pass below
    reference.simd = SimdIsa::Scalar;
    const Evaluation ev = evaluate_trajectory(model, data, samples, reference, &s);
    ASSERT_TRUE(ev.feasible) << ev.infeasibility.message();
    ASSERT_EQ(s.link_clearance_deg.size(), samples.size());
    double least = std::numeric_limits<double>::infinity();
    LinkClearanceAt at;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      ASSERT_EQ(inverse_kinematics_axes(model, d, samples[k].Rp), KinStatus::Ok);
      const LinkClearance c = link_clearance(model, d);
      EXPECT_EQ(s.link_clearance_deg[k], c.degrees()) << k;
      EXPECT_EQ(sample_value(SampleQuantity::Clearance, s, k, 0), c.degrees());
      if (c.degrees() < least) {
        least = c.degrees();
        at = {samples[k].t, c.link_a, c.link_b};
      }
    }
    const Metrics& m = ev.metrics;
    EXPECT_EQ(m.link_clearance_deg, least);
    EXPECT_EQ(metric_value("link_clearance_deg", m, std::nullopt), least);
    EXPECT_EQ(m.link_clearance_at.t_s, at.t_s);
    EXPECT_EQ(m.link_clearance_at.link_a, at.link_a);
    EXPECT_EQ(m.link_clearance_at.link_b, at.link_b);
    metric[layers == LinkLayers::Nested] = m.link_clearance_deg;
    std::cout << "paper baseline, " << to_string(layers) << " links: link_clearance_deg "
              << m.link_clearance_deg << " at t = " << m.link_clearance_at.t_s << " s, "
              << link_name(m.link_clearance_at.link_a) << " - "
              << link_name(m.link_clearance_at.link_b) << "\n";
    // The closest sample's two arcs, sampled densely: the same distance to the sampling's
    // resolution (2000 x 2000, 1.6e-3 rad = 0.09 deg).
    const std::size_t k = static_cast<std::size_t>(std::lround(m.link_clearance_at.t_s / 0.01));
    ASSERT_EQ(inverse_kinematics_axes(model, d, samples[k].Rp), KinStatus::Ok);
    std::array<GreatArc, kLinks> arcs;
    link_arcs(model, d, arcs);
    const Sampled sd =
        sampled_distance(arcs[m.link_clearance_at.link_a], arcs[m.link_clearance_at.link_b], 2000);
    EXPECT_LE(m.link_clearance_deg, sd.angle * kRadToDeg + 1e-10);
    EXPECT_LE(sd.angle * kRadToDeg, m.link_clearance_deg + sd.resolution * kRadToDeg + 1e-10);
  }
  EXPECT_GE(metric[1], metric[0]);
  // The baseline's closest approach is between two distal links, which both modes check.
  EXPECT_EQ(metric[1], metric[0]);
  EXPECT_NEAR(metric[0], 5.76997821232, 1e-9);
}

TEST(Clearance, WorkspaceClearanceIsTheLeastOverReachableOrientations) {
  // A design off the paper's, both layer modes, two tilt-and-torsion regions: one that reaches
  // past the working modes (some orientations unreachable, links crossing somewhere) and a
  // narrow one where the links keep apart. The workspace's clearance is the least clearance of
  // a resting trajectory sample at each orientation the IK reaches, whether singular or not
  // (evaluate_trajectory's single-sample pass, an independent route through the evaluation);
  // unreachable orientations do not count.
  DesignParams p = paper_design();
  p.alpha1 = 1.1;
  p.alpha2 = 1.5;
  p.gamma = 0.9;
  const auto region = [](double tilt_deg, double torsion) {
    WorkspaceRegion r;
    r.tilt_max = tilt_deg * kPi / 180;
    r.torsion_lo = -torsion;
    r.torsion_hi = torsion;
    r.samples = 400;
    return r;
  };
  EvalOptions anything;  // singular orientations count: no singularity ends the sample
  anything.serial_tol = anything.parallel_tol = 0;
  for (const LinkLayers layers : {LinkLayers::Single, LinkLayers::Nested}) {
    const Model model = with_layers(p, layers);
    Data data(model), d(model);
    for (const WorkspaceRegion& r : {region(70, 0.6), region(20, 0.1)}) {
      const auto orientations = workspace_orientations(r);
      const WorkspaceResult w = workspace_gci(model, data, orientations, EvalOptions{});
      double least = std::numeric_limits<double>::infinity();
      std::size_t reached = 0;
      for (const Eigen::Matrix3d& R : orientations) {
        const PoseSample rest = pose_from_rotation(0, R, Vec3::Zero(), Vec3::Zero());
        const Evaluation ev = evaluate_trajectory(model, d, std::span(&rest, 1), anything);
        if (ev.infeasibility.reason == Reason::NoIkRoot) continue;
        ASSERT_TRUE(ev.feasible) << ev.infeasibility.message();
        ++reached;
        least = std::min(least, ev.metrics.link_clearance_deg);
      }
      ASSERT_GT(reached, 0u);
      EXPECT_EQ(w.reachable_share, static_cast<double>(reached) / 400.0);
      EXPECT_EQ(w.link_clearance_deg, least) << to_string(layers);
      EXPECT_EQ(metric_value("workspace_link_clearance_deg", Metrics{}, std::optional(w)), least);
      std::cout << to_string(layers) << ", tilt <= " << r.tilt_max * kRadToDeg
                << " deg: workspace_link_clearance_deg " << least << " over " << reached
                << " reachable orientations\n";
      if (r.tilt_max > 1) {
        EXPECT_LT(reached, orientations.size());  // the region reaches past the working modes
      } else {
        EXPECT_EQ(reached, orientations.size());
        EXPECT_GT(least, 0.0);
      }
    }
  }
  // Nothing reachable: 0 (as a trajectory without samples), not infinity.
  const Model model(p);
  Data data(model);
  EXPECT_EQ(workspace_gci(model, data, {}, EvalOptions{}).link_clearance_deg, 0.0);
}

TEST(Clearance, MetricRowIsAMinimumInDegreesOfOneValuePerSample) {
  const MetricDef* d = find_metric("link_clearance_deg");
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->kind, MetricKind::Min);
  EXPECT_TRUE(d->higher_is_better);
  EXPECT_EQ(d->unit, "deg");
  EXPECT_EQ(d->label, "link clearance");
  EXPECT_EQ(d->sample, SampleQuantity::Clearance);
  EXPECT_EQ(per_sample(SampleQuantity::Clearance), 1);
  EXPECT_FALSE(of_absolute_value(SampleQuantity::Clearance));
  EXPECT_TRUE(d->optimizable());
  EXPECT_FALSE(d->design_only);
  // Before any sample: 0, and where unknown.
  const Model model(paper_design());
  Data data(model);
  const Evaluation ev = evaluate_trajectory(model, data, {}, EvalOptions{});
  EXPECT_EQ(ev.metrics.link_clearance_deg, 0);
  EXPECT_TRUE(std::isnan(ev.metrics.link_clearance_at.t_s));
  EXPECT_EQ(ev.metrics.link_clearance_at.link_a, -1);
}

// ---- The gradient ----

struct Serial {
  template <class F>
  void operator()(std::size_t n, F&& f) const {
    for (std::size_t k = 0; k < n; ++k) f(k);
  }
};

/// The design's scalars that a gradient seeds here: the geometry (0..3), then size and densities.
template <class S>
constexpr std::array<S DesignParamsTpl<S>::*, 8> kSeeded{
    &DesignParamsTpl<S>::alpha1, &DesignParamsTpl<S>::alpha2, &DesignParamsTpl<S>::beta,
    &DesignParamsTpl<S>::gamma,  &DesignParamsTpl<S>::radius, &DesignParamsTpl<S>::rho1,
    &DesignParamsTpl<S>::rho2,   &DesignParamsTpl<S>::rhoP};
constexpr const char* kSeededNames[] = {"alpha1", "alpha2", "beta", "gamma"};

/// Per-sample clearances (deg) of design p along the samples, by the double path.
std::vector<double> clearances(const DesignParams& p, const std::vector<PoseSample>& samples) {
  const Model model(p);
  Data d(model);
  std::vector<double> c;
  for (const PoseSample& s : samples) {
    if (inverse_kinematics_axes(model, d, s.Rp) != KinStatus::Ok) return {};
    c.push_back(link_clearance(model, d).degrees());
  }
  return c;
}

TEST(Clearance, PerSampleDualsMatchCentralDifferences) {
  std::mt19937_64 rng(808);
  const auto samples = sample(HarmonicTrajectory::paper(), TimeGrid{0, 6.5, 0.05});
  int designs = 0;
  for (int attempt = 0; attempt < 50 && designs < 3; ++attempt) {
    // Around the paper's design, not on it: other arcs and cones.
    DesignParams p = paper_design();
    p.alpha1 = test::uniform(rng, 70, 100) * test::kDeg;
    p.alpha2 = test::uniform(rng, 80, 105) * test::kDeg;
    p.beta = test::uniform(rng, 35, 55) * test::kDeg;
    p.gamma = test::uniform(rng, 20, 40) * test::kDeg;
    p.radius = test::uniform(rng, 0.1, 1.5);
    p.link_layers = designs == 1 ? LinkLayers::Nested : LinkLayers::Single;
    {
      const Model model(p);
      Data data(model);
      TimeSeries s;
      if (!evaluate_trajectory(model, data, samples, EvalOptions{}, &s).feasible) continue;
      ++designs;
      DesignParamsTpl<DesignDual> pd = p.cast<DesignDual>();
      for (std::size_t j = 0; j < kSeeded<double>.size(); ++j)
        pd.*kSeeded<DesignDual>[j] =
            DesignDual::variable(p.*kSeeded<double>[j], static_cast<int>(j));
      TrajectoryGradient g;
      trajectory_gradient(pd, samples, EvalOptions{}, g, Serial{});
      ASSERT_EQ(g.link_clearance_deg.size(), samples.size());
      // The values are the double path's.
      for (std::size_t k = 0; k < samples.size(); ++k)
        EXPECT_NEAR(sample_dual(SampleQuantity::Clearance, g, k, 0).v,
                    sample_value(SampleQuantity::Clearance, s, k, 0), 1e-11)
            << k;
      // The geometry's derivatives against central differences (h = 1e-6 rad: truncation
      // ~1e-12, rounding ~1e-16 * 100 deg / 1e-6 = 1e-8); a sample where the active pair
      // changes within the step (a kink: the differences at h and 2h disagree) is skipped.
      // Size and densities do not move the links: exactly 0.
      int compared = 0, total = 0;
      double largest = 0;  // the derivatives are not all (trivially) 0
      for (std::size_t j = 0; j < 4; ++j) {
        const double h = 1e-6;
        auto moved = [&](double step) {
          DesignParams q = p;
          q.*kSeeded<double>[j] += step;
          return clearances(q, samples);
        };
        const std::vector<double> p1 = moved(h), m1 = moved(-h), p2 = moved(2 * h),
                                  m2 = moved(-2 * h);
        ASSERT_EQ(p1.size(), samples.size());
        ASSERT_EQ(p2.size(), samples.size());
        ASSERT_EQ(m1.size(), samples.size());
        ASSERT_EQ(m2.size(), samples.size());
        for (std::size_t k = 0; k < samples.size(); ++k) {
          ++total;
          const double fd = (p1[k] - m1[k]) / (2 * h), fd2 = (p2[k] - m2[k]) / (4 * h);
          const double tol = 1e-6 * std::max(1.0, std::abs(fd));
          if (std::abs(fd - fd2) > 10 * tol) continue;
          ++compared;
          const DesignDual& q = sample_dual(SampleQuantity::Clearance, g, k, 0);
          EXPECT_NEAR(q.d[j], fd, tol) << kSeededNames[j] << " at t = " << samples[k].t;
          largest = std::max(largest, std::abs(q.d[j]));
        }
      }
      EXPECT_GE(compared, total * 95 / 100);
      EXPECT_GT(largest, 1.0);  // deg/rad
      for (std::size_t k = 0; k < samples.size(); ++k)
        for (std::size_t j = 4; j < kSeeded<double>.size(); ++j)
          EXPECT_EQ(g.link_clearance_deg[k].d[j], 0.0);
    }
  }
  EXPECT_EQ(designs, 3);
}

}  // namespace
}  // namespace spm
