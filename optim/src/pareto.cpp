#include "spm/optim/pareto.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pagmo_module.hpp"

namespace spm::optim {

bool dominates(const ObjectiveVector& a, const ObjectiveVector& b) {
  bool better = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] > b[i]) return false;
    if (a[i] < b[i]) better = true;
  }
  return better;
}

std::vector<std::size_t> non_dominated(const std::vector<ObjectiveVector>& f) {
  // In lexicographic order a point's dominators all come before it, and a dominated dominator
  // has a kept one before it that dominates both: each point is compared with the kept points
  // only (O(n log n + n * front) instead of O(n^2)). The stable sort keeps the first of equal
  // points, by index, as the one kept.
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < f.size(); ++i)
    if (std::all_of(f[i].begin(), f[i].end(), [](double v) { return std::isfinite(v); }))
      order.push_back(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return f[a] < f[b]; });
  std::vector<std::size_t> out;
  if (!order.empty() && f[order[0]].size() == 2) {
    // Two objectives: in lexicographic order a point is kept exactly when its second objective
    // is below every kept one's (a kept point with a smaller first objective and a second one
    // not above it dominates it or, equal, makes it a duplicate).
    for (std::size_t i : order)
      if (out.empty() || f[i][1] < f[out.back()][1]) out.push_back(i);
    std::sort(out.begin(), out.end());
    return out;
  }
  for (std::size_t i : order) {
    bool keep = true;
    for (std::size_t j : out)
      if (f[j] == f[i] || dominates(f[j], f[i])) {
        keep = false;
        break;
      }
    if (keep) out.push_back(i);
  }
  std::sort(out.begin(), out.end());
  return out;
}

double hypervolume(const std::vector<ObjectiveVector>& f, const ObjectiveVector& ref) {
  std::vector<std::vector<double>> pts;
  for (const auto& p : f) {
    bool inside = p.size() == ref.size();
    for (std::size_t i = 0; inside && i < p.size(); ++i)
      inside = std::isfinite(p[i]) && p[i] < ref[i];
    if (inside) pts.push_back(p);
  }
  if (pts.empty()) return 0.0;
  return detail::pagmo_api().hypervolume(pts, ref);
}

void ideal_nadir(const std::vector<ObjectiveVector>& f, ObjectiveVector& lo, ObjectiveVector& hi) {
  lo = f.front();
  hi = f.front();
  for (const auto& p : f)
    for (std::size_t i = 0; i < p.size(); ++i) {
      lo[i] = std::min(lo[i], p[i]);
      hi[i] = std::max(hi[i], p[i]);
    }
}

ObjectiveVector padded_nadir(const std::vector<ObjectiveVector>& front, double pad) {
  if (front.empty()) throw std::invalid_argument("padded_nadir of an empty front");
  const std::size_t m = front[0].size();
  ObjectiveVector lo(m, std::numeric_limits<double>::infinity()),
      hi(m, -std::numeric_limits<double>::infinity());
  for (const auto& p : front)
    for (std::size_t i = 0; i < m; ++i) {
      lo[i] = std::min(lo[i], p[i]);
      hi[i] = std::max(hi[i], p[i]);
    }
  ObjectiveVector ref(m);
  for (std::size_t i = 0; i < m; ++i) {
    const double range = hi[i] - lo[i];
    ref[i] = hi[i] + pad * (range > 0 ? range : (hi[i] != 0 ? std::abs(hi[i]) : 1.0));
  }
  return ref;
}

namespace {
void ranges(const std::vector<ObjectiveVector>& front, ObjectiveVector& lo, ObjectiveVector& span) {
  const std::size_t m = front[0].size();
  lo.assign(m, std::numeric_limits<double>::infinity());
  ObjectiveVector hi(m, -std::numeric_limits<double>::infinity());
  for (const auto& p : front)
    for (std::size_t i = 0; i < m; ++i) {
      lo[i] = std::min(lo[i], p[i]);
      hi[i] = std::max(hi[i], p[i]);
    }
  span.resize(m);
  for (std::size_t i = 0; i < m; ++i) span[i] = hi[i] > lo[i] ? hi[i] - lo[i] : 1.0;
}
}  // namespace

double spacing(const std::vector<ObjectiveVector>& front) {
  if (front.size() < 3) return 0.0;
  ObjectiveVector lo, span;
  ranges(front, lo, span);
  std::vector<double> d(front.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < front.size(); ++i)
    for (std::size_t j = 0; j < front.size(); ++j) {
      if (i == j) continue;
      double s = 0;
      for (std::size_t k = 0; k < lo.size(); ++k)
        s += std::abs(front[i][k] - front[j][k]) / span[k];
      d[i] = std::min(d[i], s);
    }
  double mean = 0;
  for (double v : d) mean += v;
  mean /= static_cast<double>(d.size());
  double var = 0;
  for (double v : d) var += (v - mean) * (v - mean);
  return std::sqrt(var / static_cast<double>(d.size() - 1));
}

std::size_t knee(const std::vector<ObjectiveVector>& front) {
  if (front.empty()) throw std::invalid_argument("knee of an empty front");
  const std::size_t m = front[0].size();
  if (m < 2 || m > 3) throw std::invalid_argument("knee needs two or three objectives");
  ObjectiveVector lo, span;
  ranges(front, lo, span);
  auto norm = [&](const ObjectiveVector& p) {
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < m; ++i) q[static_cast<Eigen::Index>(i)] = (p[i] - lo[i]) / span[i];
    return q;
  };
  // Extremes: the best point in each objective.
  std::vector<Eigen::Vector3d> ext;
  for (std::size_t i = 0; i < m; ++i) {
    std::size_t b = 0;
    for (std::size_t k = 1; k < front.size(); ++k)
      if (front[k][i] < front[b][i]) b = k;
    ext.push_back(norm(front[b]));
  }
  Eigen::Vector3d n;
  if (m == 2) {
    const Eigen::Vector3d d = ext[1] - ext[0];
    n = Eigen::Vector3d(-d[1], d[0], 0);
  } else {
    n = (ext[1] - ext[0]).cross(ext[2] - ext[0]);
  }
  if (n.norm() == 0) return 0;
  n.normalize();
  // Orient the normal towards the ideal point (the origin of the normalized space).
  if (n.dot(Eigen::Vector3d::Zero() - ext[0]) < 0) n = -n;
  std::size_t best = 0;
  double best_d = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < front.size(); ++k) {
    const double dist = n.dot(norm(front[k]) - ext[0]);
    if (dist > best_d) {
      best_d = dist;
      best = k;
    }
  }
  return best;
}

namespace {
bool finite(const ObjectiveVector& p) {
  return std::all_of(p.begin(), p.end(), [](double v) { return std::isfinite(v); });
}

/// The points normalized by (f - lo) / (hi - lo), a span that is not positive taken as 1.
std::vector<ObjectiveVector> normalized(const std::vector<ObjectiveVector>& f,
                                        const ObjectiveVector& lo, const ObjectiveVector& hi) {
  std::vector<ObjectiveVector> out;
  out.reserve(f.size());
  for (const auto& p : f) {
    if (p.size() != lo.size() || p.size() != hi.size())
      throw std::invalid_argument("front point and normalization of different dimensions");
    ObjectiveVector q(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double span = hi[i] - lo[i];
      q[i] = (p[i] - lo[i]) / (span > 0 ? span : 1.0);
    }
    out.push_back(std::move(q));
  }
  return out;
}

double distance(const ObjectiveVector& a, const ObjectiveVector& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s);
}
}  // namespace

std::optional<FrontGap> largest_gap(const std::vector<ObjectiveVector>& front,
                                    const ObjectiveVector& lo, const ObjectiveVector& hi) {
  const std::vector<ObjectiveVector> q = normalized(front, lo, hi);
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < front.size(); ++i)
    if (finite(front[i])) idx.push_back(i);
  if (idx.size() < 2) return std::nullopt;
  FrontGap g;
  g.distance = -1;
  if (lo.size() == 2) {
    std::stable_sort(idx.begin(), idx.end(),
                     [&](std::size_t a, std::size_t b) { return q[a] < q[b]; });
    for (std::size_t k = 1; k < idx.size(); ++k) {
      const double d = distance(q[idx[k - 1]], q[idx[k]]);
      if (d > g.distance) g = {d, idx[k - 1], idx[k]};
    }
    return g;
  }
  for (std::size_t i : idx) {
    double nearest = std::numeric_limits<double>::infinity();
    std::size_t nj = i;
    for (std::size_t j : idx) {
      if (j == i) continue;
      const double d = distance(q[i], q[j]);
      if (d < nearest) {
        nearest = d;
        nj = j;
      }
    }
    if (nearest > g.distance) g = {nearest, i, nj};
  }
  return g;
}

FrontHoles front_holes(const std::vector<ObjectiveVector>& method_front,
                       const std::vector<ObjectiveVector>& merged_front, const ObjectiveVector& lo,
                       const ObjectiveVector& hi, double threshold) {
  const std::vector<ObjectiveVector> qm = normalized(method_front, lo, hi),
                                     qf = normalized(merged_front, lo, hi);
  std::vector<std::size_t> mine;
  for (std::size_t j = 0; j < method_front.size(); ++j)
    if (finite(method_front[j])) mine.push_back(j);
  FrontHoles h;
  for (std::size_t i = 0; i < merged_front.size(); ++i) {
    if (!finite(merged_front[i])) continue;
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t j : mine) nearest = std::min(nearest, distance(qf[i], qm[j]));
    if (!(nearest > threshold)) continue;
    const ObjectiveVector& p = merged_front[i];
    if (h.count == 0) {
      h.lo = p;
      h.hi = p;
    }
    for (std::size_t k = 0; k < p.size(); ++k) {
      h.lo[k] = std::min(h.lo[k], p[k]);
      h.hi[k] = std::max(h.hi[k], p[k]);
    }
    ++h.count;
    h.largest_distance = std::max(h.largest_distance, nearest);
    h.points.push_back(i);
  }
  return h;
}

}  // namespace spm::optim
