// Link interference (docs/CONVENTIONS.md section 9): the geodesic distance between two
// great-circle arcs on the unit sphere in closed form, and the clearance of the mechanism's links
// at one pose, the smallest such distance over the pairs of links that can touch. Templated on the
// scalar (double, or the design duals of spm/gradient.hpp); fixed-size and allocation-free.
//
// Why a closed form is exact. Let A and B be arcs of angle in (0, pi), on great circles with unit
// normals n_a and n_b. The distance of a point p to B's whole great circle is asin|p . n_b|; along
// A's great circle, p(t) . n_b = |n_a x n_b| sin(t - t0) is a sinusoid, so the distance to B's
// great circle has no local minimum along A other than its zeros (the two points
// +-(n_a x n_b) / |n_a x n_b| where the great circles meet); its other critical points are
// maxima. Suppose the smallest distance between A and B were positive and attained at a point p
// inside A and a point q inside B. Then q is p's foot on B's great circle, and so are the feet
// of the points of A near p: near p, the distance from A to B is the distance to B's great
// circle, which would have an interior local minimum that is not a zero. So the minimum is 0
// where the arcs cross (a meeting point of the great circles on both arcs), or it is attained
// with an endpoint of one of the arcs: it is the smallest of the four endpoint-to-arc distances.
// A point's distance to an arc is atan2(|p . n|, |p - (p . n) n|) (the distance to the great
// circle) when its foot on the great circle lies within the arc, else the smaller endpoint angle
// atan2(|p x a|, p . a): along the great circle the cosine of the distance is |q| cos(t - t_q),
// whose only critical points are the foot t_q (the maximum) and its antipode.
//
// Two arcs on (nearly) the same great circle, |n_a x n_b| <= kCoplanarSin, skip the crossing
// test (the meeting points are not defined): there every point of either arc is within
// kCoplanarSin of the other's great circle, and the endpoint-to-arc distances give the answer
// (an endpoint inside the other arc: overlapping arcs, distance ~1e-16; otherwise the gap along
// the circle) to within about kCoplanarSin.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <type_traits>

#include "spm/ad.hpp"
#include "spm/kinematics.hpp"
#include "spm/model.hpp"

namespace spm {

/// A great-circle arc on the unit sphere: from `a` to `b` (unit vectors, arc angle in (0, pi)),
/// `n` the unit normal of its plane, (a x b) / |a x b|: the arc turns from a to b about n.
/// `ea` = n x a and `eb` = b x n are the normals of the planes that bound the arc's wedge: a
/// point p lies within the wedge when det(a, p, n) = p . ea >= 0 and det(p, b, n) = p . eb >= 0.
template <class S>
struct GreatArcTpl {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  Vec3 a, b, n, ea, eb;

  static GreatArcTpl through(const Vec3& from, const Vec3& to) {
    using std::sqrt;
    GreatArcTpl arc;
    arc.a = from;
    arc.b = to;
    const Vec3 c = from.cross(to);
    arc.n = c / sqrt(c.squaredNorm());
    arc.ea = arc.n.cross(from);
    arc.eb = to.cross(arc.n);
    return arc;
  }
  /// Whether point p's projection on the arc's plane lies within the arc (p's foot on the
  /// great circle between a and b, ends included): the same test for p as for its projection
  /// p - (p . n) n, since ea and eb are normal to n.
  bool foot_within(const Vec3& p) const { return p.dot(ea) >= S(0) && p.dot(eb) >= S(0); }
};
using GreatArc = GreatArcTpl<double>;

/// Below this |n_a x n_b| (the sine of the angle between the arcs' planes) two arcs are taken to
/// lie on one great circle: no crossing test, the endpoint distances alone.
inline constexpr double kCoplanarSin = 1e-12;

/// Where the closest approach of two arcs is.
enum class ArcDistanceCase : std::uint8_t {
  Crossing,         ///< the arcs cross (or touch): distance exactly 0
  PointToInterior,  ///< an endpoint of one arc to its foot inside the other arc
  PointToEndpoint   ///< an endpoint of one arc to an endpoint of the other
};
/// "crossing", "point_to_interior", "point_to_endpoint".
inline const char* to_string(ArcDistanceCase c) {
  switch (c) {
    case ArcDistanceCase::Crossing:
      return "crossing";
    case ArcDistanceCase::PointToInterior:
      return "point_to_interior";
    case ArcDistanceCase::PointToEndpoint:
      return "point_to_endpoint";
  }
  return "unknown";
}

/// The closest approach of arcs A and B, before its angle is taken. The endpoints are numbered
/// 0: A.a, 1: A.b, 2: B.a, 3: B.b. `key` ranks candidates without a square root or a
/// trigonometric call: an increasing function of the distance d in [0, pi], sin^2 d up to
/// d = pi/2 and 2 - sin^2 d beyond, accurate at small d (from (p . n)^2 to a foot, from the
/// chord e = |p - q|^2 = 4 sin^2(d/2) to an endpoint: sin^2 d = e (1 - e/4)).
template <class S>
struct ArcApproachTpl {
  S key = S(0);
  ArcDistanceCase kind = ArcDistanceCase::Crossing;
  int from = -1;  ///< the endpoint the distance is measured from (-1 for a crossing)
  int to = -1;    ///< PointToEndpoint: the other arc's endpoint; -1 otherwise
};

/// The full answer of arc_distance: the angle, the case and the closest points.
template <class S>
struct ArcDistanceTpl {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  S angle = S(0);  ///< rad, in [0, pi]
  ArcDistanceCase kind = ArcDistanceCase::Crossing;
  int from = -1, to = -1;  ///< as ArcApproachTpl's
  Vec3 on_a, on_b;         ///< the closest points of A and of B (unit; equal at a crossing)
};
using ArcDistance = ArcDistanceTpl<double>;

namespace clearance_detail {

/// Above every key (at most 2).
inline constexpr double kNoKey = 3;

template <class S>
const Eigen::Matrix<S, 3, 1>& endpoint(const GreatArcTpl<S>& A, const GreatArcTpl<S>& B, int k) {
  switch (k) {
    case 0:
      return A.a;
    case 1:
      return A.b;
    case 2:
      return B.a;
    default:
      return B.b;
  }
}

/// |v| with derivative 0 at v = 0 (where sqrt's derivative would give 0 * inf).
template <class S>
S safe_norm(const Eigen::Matrix<S, 3, 1>& v) {
  using std::sqrt;
  const S s = v.squaredNorm();
  return s > S(0) ? sqrt(s) : S(0);
}

/// The key of an endpoint at chord^2 e (in [0, 4]).
template <class S>
S endpoint_key(const S& e) {
  const S s2 = e * (S(1) - S(0.25) * e);
  return e <= S(2) ? s2 : S(2) - s2;
}

/// Point p (endpoint `from`) against arc X, whose endpoints are numbered x0, x0 + 1: its foot
/// within X (sin d = |p . n|, d <= pi/2) or the nearer endpoint.
template <class S>
void point_to_arc(const Eigen::Matrix<S, 3, 1>& p, int from, const GreatArcTpl<S>& X, int x0,
                  ArcApproachTpl<S>& best) {
  if (X.foot_within(p)) {
    const S pn = p.dot(X.n);
    const S s2 = pn * pn;
    if (s2 < S(1)) {  // p is not a pole of X's great circle (there every point is pi/2 away)
      if (s2 < best.key) best = {s2, ArcDistanceCase::PointToInterior, from, -1};
      return;
    }
  }
  const S ka = endpoint_key<S>((p - X.a).squaredNorm());
  const S kb = endpoint_key<S>((p - X.b).squaredNorm());
  if (ka < best.key) best = {ka, ArcDistanceCase::PointToEndpoint, from, x0};
  if (kb < best.key) best = {kb, ArcDistanceCase::PointToEndpoint, from, x0 + 1};
}

}  // namespace clearance_detail

/// Whether arcs A and B cross: +1 where c = n_a x n_b lies on both, -1 where -c does, 0 when
/// neither does or the arcs lie on (nearly) one great circle (|c| <= kCoplanarSin). c, not
/// normalized (only signs matter), lies on both planes; it or -c lies within an arc when both
/// of the arc's determinants det(a, c, n) = c . ea, det(c, b, n) = c . eb have that sign (ends
/// included).
template <class S>
int crossing_sign(const GreatArcTpl<S>& A, const GreatArcTpl<S>& B) {
  const Eigen::Matrix<S, 3, 1> c = A.n.cross(B.n);
  if (!(c.squaredNorm() > S(kCoplanarSin * kCoplanarSin))) return 0;
  const S a1 = c.dot(A.ea), a2 = c.dot(A.eb), b1 = c.dot(B.ea), b2 = c.dot(B.eb);
  if (a1 >= S(0) && a2 >= S(0) && b1 >= S(0) && b2 >= S(0)) return 1;
  if (a1 <= S(0) && a2 <= S(0) && b1 <= S(0) && b2 <= S(0)) return -1;
  return 0;
}

/// The closest approach of arcs A and B (see the top of this file): a crossing when a meeting
/// point of their great circles lies on both (distance 0), otherwise the best of the four
/// endpoint-to-arc candidates. Ties go to the first candidate in the order a0, a1 (against B),
/// b0, b1 (against A).
template <class S>
ArcApproachTpl<S> arc_approach(const GreatArcTpl<S>& A, const GreatArcTpl<S>& B) {
  if (crossing_sign(A, B) != 0) return {S(0), ArcDistanceCase::Crossing, -1, -1};
  ArcApproachTpl<S> best;
  best.key = S(clearance_detail::kNoKey);
  clearance_detail::point_to_arc(A.a, 0, B, 2, best);
  clearance_detail::point_to_arc(A.b, 1, B, 2, best);
  clearance_detail::point_to_arc(B.a, 2, A, 0, best);
  clearance_detail::point_to_arc(B.b, 3, A, 0, best);
  return best;
}

/// The angle of an approach, rad: 0 for a crossing, atan2(|p . n|, |p - (p . n) n|) from an
/// endpoint p to the interior of the other arc, atan2(|p x e|, p . e) between two endpoints.
template <class S>
S approach_angle(const ArcApproachTpl<S>& ap, const GreatArcTpl<S>& A, const GreatArcTpl<S>& B) {
  using std::abs;
  using std::atan2;
  using std::sqrt;
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  if (ap.kind == ArcDistanceCase::Crossing) return S(0);
  const Vec3& p = clearance_detail::endpoint(A, B, ap.from);
  if (ap.kind == ArcDistanceCase::PointToInterior) {
    const Vec3& n = ap.from < 2 ? B.n : A.n;
    const S pn = p.dot(n);
    return atan2(abs(pn), sqrt((p - pn * n).squaredNorm()));
  }
  const Vec3& e = clearance_detail::endpoint(A, B, ap.to);
  return atan2(clearance_detail::safe_norm(p.cross(e)), p.dot(e));
}

/// The geodesic distance between arcs A and B with its case and closest points.
template <class S>
ArcDistanceTpl<S> arc_distance(const GreatArcTpl<S>& A, const GreatArcTpl<S>& B) {
  using std::sqrt;
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  const ArcApproachTpl<S> ap = arc_approach(A, B);
  ArcDistanceTpl<S> r;
  r.angle = approach_angle(ap, A, B);
  r.kind = ap.kind;
  r.from = ap.from;
  r.to = ap.to;
  if (ap.kind == ArcDistanceCase::Crossing) {
    Vec3 c = A.n.cross(B.n);
    c /= sqrt(c.squaredNorm());
    if (crossing_sign(A, B) < 0) c = -c;
    r.on_a = r.on_b = c;
    return r;
  }
  const Vec3& p = clearance_detail::endpoint(A, B, ap.from);
  Vec3 q;
  if (ap.kind == ArcDistanceCase::PointToEndpoint) {
    q = clearance_detail::endpoint(A, B, ap.to);
  } else {
    const Vec3& n = ap.from < 2 ? B.n : A.n;
    q = p - p.dot(n) * n;
    q /= sqrt(q.squaredNorm());
  }
  r.on_a = ap.from < 2 ? p : q;
  r.on_b = ap.from < 2 ? q : p;
  return r;
}

/// The same from the arcs' endpoints (unit vectors, each arc's angle in (0, pi)).
template <class S>
ArcDistanceTpl<S> arc_distance(const Eigen::Matrix<S, 3, 1>& a0, const Eigen::Matrix<S, 3, 1>& a1,
                               const Eigen::Matrix<S, 3, 1>& b0, const Eigen::Matrix<S, 3, 1>& b1) {
  return arc_distance(GreatArcTpl<S>::through(a0, a1), GreatArcTpl<S>::through(b0, b1));
}

// ---- The links of the mechanism ----

/// The six links: 0, 1, 2 the proximal links of legs 1, 2, 3 (arc u_i -> w_i, angle alpha1);
/// 3, 4, 5 the distal links (arc w_i -> v_i, angle alpha2).
inline constexpr int kLinks = 6;
constexpr int proximal_link(int leg) { return leg; }  ///< leg 0-based
constexpr int distal_link(int leg) { return 3 + leg; }
constexpr bool is_distal(int link) { return link >= 3; }
constexpr int link_leg(int link) { return link % 3; }  ///< 0-based
/// "proximal 1" ... "distal 3" (legs 1-based), "none" for an index outside 0..5 (e.g. -1).
inline const char* link_name(int link) {
  constexpr const char* kNames[kLinks] = {"proximal 1", "proximal 2", "proximal 3",
                                          "distal 1",   "distal 2",   "distal 3"};
  return link >= 0 && link < kLinks ? kNames[link] : "none";
}

struct LinkPair {
  int a, b;  ///< link indices, a < b
};
/// Every pair of links of two different legs: the same-kind pairs first (proximal-proximal and
/// distal-distal, the "nested" set), then the proximal-distal ones. 12 pairs.
// clang-format off
inline constexpr std::array<LinkPair, 12> kLinkPairs{{
    {0, 1}, {0, 2}, {1, 2},                          // proximal-proximal
    {3, 4}, {3, 5}, {4, 5},                          // distal-distal
    {0, 4}, {0, 5}, {1, 3}, {1, 5}, {2, 3}, {2, 4},  // proximal i - distal j
}};
// clang-format on
/// The pairs link_clearance checks (section 9): single, all 12; nested, the 6 same-kind pairs.
constexpr std::span<const LinkPair> checked_link_pairs(LinkLayers layers) {
  return std::span<const LinkPair>(kLinkPairs).first(layers == LinkLayers::Single ? 12 : 6);
}

/// The arc from `a` to `b` whose unit tangent at a, towards b, is `t`: normal n = a x t (unit:
/// a and t are orthonormal), without a square root.
template <class S>
GreatArcTpl<S> great_arc_with_tangent(const Eigen::Matrix<S, 3, 1>& a,
                                      const Eigen::Matrix<S, 3, 1>& b,
                                      const Eigen::Matrix<S, 3, 1>& t) {
  GreatArcTpl<S> arc;
  arc.a = a;
  arc.b = b;
  arc.n = a.cross(t);
  arc.ea = arc.n.cross(a);
  arc.eb = b.cross(arc.n);
  return arc;
}

/// The arc of `link` at the pose of `data` (after inverse_kinematics_axes): proximal u_i -> w_i
/// with tangent n_prox_i at u_i (w_i = cos(alpha1) u_i + sin(alpha1) n_prox_i), distal
/// w_i -> v_i with tangent n_dist_i at w_i (likewise), so the normals u_i x n_prox_i and
/// w_i x n_dist_i are unit without a square root.
template <class S>
GreatArcTpl<S> link_arc(const ModelTpl<S>& model, const DataTpl<S>& data, int link) {
  const auto i = static_cast<std::size_t>(link_leg(link));
  return is_distal(link) ? great_arc_with_tangent(data.w[i], data.v[i], data.n_dist[i])
                         : great_arc_with_tangent(model.u[i], data.w[i], data.n_prox[i]);
}

/// The arcs of the six links at the pose of `data` (after inverse_kinematics_axes).
template <class S>
void link_arcs(const ModelTpl<S>& model, const DataTpl<S>& data,
               std::array<GreatArcTpl<S>, kLinks>& arcs) {
  for (int l = 0; l < kLinks; ++l) arcs[static_cast<std::size_t>(l)] = link_arc(model, data, l);
}

/// The same arcs of the plain values (double) whatever S is: for design duals, of the axes'
/// values (no derivative is carried).
template <class S>
void link_arcs_values(const ModelTpl<S>& model, const DataTpl<S>& data,
                      std::array<GreatArc, kLinks>& arcs) {
  if constexpr (std::is_same_v<S, double>) {
    link_arcs(model, data, arcs);
  } else {
    auto val = [](const Eigen::Matrix<S, 3, 1>& v) {
      return Eigen::Vector3d(ad::value(v[0]), ad::value(v[1]), ad::value(v[2]));
    };
    for (std::size_t i = 0; i < 3; ++i) {
      const Eigen::Vector3d w = val(data.w[i]);
      arcs[static_cast<std::size_t>(proximal_link(static_cast<int>(i)))] =
          great_arc_with_tangent(val(model.u[i]), w, val(data.n_prox[i]));
      arcs[static_cast<std::size_t>(distal_link(static_cast<int>(i)))] =
          great_arc_with_tangent(w, val(data.v[i]), val(data.n_dist[i]));
    }
  }
}

/// The clearance of the links at one pose: the smallest distance over the pairs the model's
/// link_layers checks, and the pair where it is (the first such pair in checked_link_pairs'
/// order on a tie).
template <class S>
struct LinkClearanceTpl {
  S angle = S(0);  ///< rad
  int link_a = -1, link_b = -1;
  ArcDistanceCase kind = ArcDistanceCase::Crossing;
  S degrees() const { return angle * S(180.0 / std::numbers::pi); }
};
using LinkClearance = LinkClearanceTpl<double>;

namespace clearance_detail {

/// The nine axes as points: 0..2 u_i, 3..5 w_i, 6..8 v_i; link l runs from point l to point
/// l + 3.
constexpr int link_start(int link) { return link; }
constexpr int link_end(int link) { return link + 3; }

/// Each pair of kLinkPairs' four candidates, (point, link), in arc_approach's order: the first
/// link's ends against the second link, then the second's ends against the first.
inline constexpr auto kPairCandidates = [] {
  std::array<std::array<std::array<std::uint8_t, 2>, 4>, kLinkPairs.size()> c{};
  for (std::size_t k = 0; k < kLinkPairs.size(); ++k) {
    const auto [a, b] = kLinkPairs[k];
    auto u8 = [](int v) { return static_cast<std::uint8_t>(v); };
    c[k] = {{{u8(link_start(a)), u8(b)},
             {u8(link_end(a)), u8(b)},
             {u8(link_start(b)), u8(a)},
             {u8(link_end(b)), u8(a)}}};
  }
  return c;
}();

}  // namespace clearance_detail

/// link_clearance after inverse_kinematics_axes (uses model.u, data.w, data.v). Ranked on the
/// plain values (double, whatever S is) by arc_approach's candidates in its order, pair after
/// pair: every dot of an axis with an arc's normals comes from one small matrix product, the
/// crossing test runs only where each arc of a pair meets the other's great circle (its ends'
/// dots with the other's normal not of one sign), and an end whose foot lies outside the other
/// arc gets its endpoint chords only when its distance to the great circle is below the best so
/// far. A crossing ends the search: the clearance is 0, with derivative 0. Only the closest
/// pair's angle is taken, in S (for design duals: the active pair's derivative).
template <class S>
LinkClearanceTpl<S> link_clearance(const ModelTpl<S>& model, const DataTpl<S>& data) {
  namespace cd = clearance_detail;
  std::array<GreatArc, kLinks> arcs;
  link_arcs_values(model, data, arcs);
  // Every point's dots with every arc's normal and wedge normals at once (a vectorized 18 x 3
  // by 3 x 9 product; about a third of the entries are needed, same-leg ones are not): column p
  // holds n_l . p in row l, ea_l . p in row 6 + l, eb_l . p in row 12 + l.
  Eigen::Matrix<double, 18, 3> M;
  Eigen::Matrix<double, 3, 9> P;
  for (int l = 0; l < kLinks; ++l) {
    const GreatArc& X = arcs[static_cast<std::size_t>(l)];
    M.row(l) = X.n.transpose();
    M.row(6 + l) = X.ea.transpose();
    M.row(12 + l) = X.eb.transpose();
    P.col(cd::link_start(l)) = X.a;
    P.col(cd::link_end(l)) = X.b;
  }
  Eigen::Matrix<double, 18, 9> D;
  D.noalias() = M.lazyProduct(P);
  const bool single = model.params().link_layers == LinkLayers::Single;
  const std::size_t np = single ? 12 : 6;
  ArcApproachTpl<double> best;
  best.key = cd::kNoKey;
  std::size_t best_k = np;
  for (std::size_t k = 0; k < np; ++k) {
    const auto& c = cd::kPairCandidates[k];  // (point, link) of each candidate
    const auto& [la, lb] = kLinkPairs[k];
    auto pn = [&](std::size_t from) { return D(c[from][1], c[from][0]); };
    const bool a_meets = !(pn(0) * pn(1) > 0), b_meets = !(pn(2) * pn(3) > 0);
    if (a_meets && b_meets &&
        crossing_sign(arcs[static_cast<std::size_t>(la)], arcs[static_cast<std::size_t>(lb)]) !=
            0) {
      best = {0.0, ArcDistanceCase::Crossing, -1, -1};
      best_k = k;
      break;
    }
    for (int from = 0; from < 4; ++from) {
      const std::uint8_t p = c[static_cast<std::size_t>(from)][0];
      const std::uint8_t l = c[static_cast<std::size_t>(from)][1];
      const double s2 = D(l, p) * D(l, p);
      // The distance to the arc is at least that to its great circle, asin |p . n|: a point
      // whose foot is outside gets its endpoint keys only when that bound is below the best.
      if (!(s2 < best.key)) continue;
      if (D(6 + l, p) >= 0 && D(12 + l, p) >= 0 && s2 < 1) {  // the foot inside the arc
        best = {s2, ArcDistanceCase::PointToInterior, from, -1};
        best_k = k;
        continue;
      }
      const GreatArc& X = arcs[l];
      const int other = from < 2 ? 2 : 0;  // the other arc's first endpoint number
      const double ka = cd::endpoint_key((P.col(p) - X.a).squaredNorm());
      const double kb = cd::endpoint_key((P.col(p) - X.b).squaredNorm());
      if (ka < best.key) {
        best = {ka, ArcDistanceCase::PointToEndpoint, from, other};
        best_k = k;
      }
      if (kb < best.key) {
        best = {kb, ArcDistanceCase::PointToEndpoint, from, other + 1};
        best_k = k;
      }
    }
  }
  LinkClearanceTpl<S> r;
  r.kind = best.kind;
  if (best_k == np) {  // no candidate ranked: non-finite axes
    r.angle = S(std::numeric_limits<double>::quiet_NaN());
    return r;
  }
  r.link_a = kLinkPairs[best_k].a;
  r.link_b = kLinkPairs[best_k].b;
  if constexpr (std::is_same_v<S, double>) {
    r.angle = approach_angle(best, arcs[static_cast<std::size_t>(r.link_a)],
                             arcs[static_cast<std::size_t>(r.link_b)]);
  } else {
    const ArcApproachTpl<S> ap{S(best.key), best.kind, best.from, best.to};
    r.angle = approach_angle(ap, link_arc(model, data, r.link_a), link_arc(model, data, r.link_b));
  }
  return r;
}

}  // namespace spm
