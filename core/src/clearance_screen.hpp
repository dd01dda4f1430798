// Which poses' link clearance cannot be below the least so far (docs/CONVENTIONS.md section 9),
// for evaluate.cpp (the trajectory's samples) and workspace.cpp (the workspace's orientations).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "spm/model.hpp"

namespace spm {

/// The frames of the six links at one pose: the proximal link's (u_i, n_prox_i, u_i x n_prox_i)
/// moves as n_prox_i does, the distal link's is (w_i, n_dist_i, b_i = w_i x n_dist_i).
struct LinkFrames {
  std::array<Eigen::Vector3d, 3> n_prox, w, n_dist, b;
};

/// The frames of `data` after inverse_kinematics_axes.
inline LinkFrames frames_of(const Data& data) {
  LinkFrames f;
  for (int i = 0; i < 3; ++i) {
    f.n_prox[i] = data.n_prox[i];
    f.w[i] = data.w[i];
    f.n_dist[i] = data.n_dist[i];
    f.b[i] = data.w[i].cross(data.n_dist[i]);
  }
  return f;
}

/// The axes of `data` after inverse_kinematics_axes, as ClearanceScreen reads them.
struct DataAxes {
  const Data& d;
  Eigen::Vector3d n_prox(int i) const { return d.n_prox[i]; }
  Eigen::Vector3d w(int i) const { return d.w[i]; }
  Eigen::Vector3d n_dist(int i) const { return d.n_dist[i]; }
};

/// Which poses' link clearance cannot be the least so far, from the last one computed exactly
/// (the reference): a link is a rigid arc, so between two poses no point of it moves farther
/// than the angle of the link's rotation, and the distance between two arcs changes by at most
/// the sum of their two displacements (the triangle inequality on the sphere). A rotation R of
/// angle phi has |R - I|_F = 2 sqrt(2) sin(phi/2): with the link's frame F (LinkFrames), phi =
/// 2 asin(|F_k - F_ref|_F / (2 sqrt 2)). A pose whose clearance is then provably above the least
/// so far by a margin is excluded; the least value and its first pose (and pair) are those of
/// computing every pose. The frames may come from the vectorized kernel (equal to the scalar
/// ones to rounding, far below the margin).
class ClearanceScreen {
 public:
  /// Whether the clearance at the pose of axes `f` (DataAxes, or the kernel's lane axes: any
  /// type with n_prox(i), w(i), n_dist(i)) is provably above `least_deg` (then it need not be
  /// computed).
  template <class Axes>
  bool excludes(const Axes& f, double least_deg) const {
    if (!have_) return false;
    if (least_deg <= 0) return true;  // nothing is below 0; the first crossing is kept
    const double room = ref_deg_ - least_deg - kMarginDeg;  // what the links may move, deg
    if (!(room > 0)) return false;
    // The two largest chord-like displacements c = |F - F_ref|_F / sqrt 2 (<= 2), ranked by
    // their squares.
    double s1 = 0, s2 = 0;
    auto take = [&](double sq) {
      if (sq > s1) {
        s2 = s1;
        s1 = sq;
      } else if (sq > s2) {
        s2 = sq;
      }
    };
    for (int i = 0; i < 3; ++i) {
      take((f.n_prox(i) - ref_.n_prox[i]).squaredNorm());  // |dF|_F / sqrt 2 = |d n_prox|
      const Eigen::Vector3d w = f.w(i), n = f.n_dist(i);
      take(((w - ref_.w[i]).squaredNorm() + (n - ref_.n_dist[i]).squaredNorm() +
            (w.cross(n) - ref_.b[i]).squaredNorm()) /
           2);
    }
    const double c1 = std::sqrt(s1), c2 = std::sqrt(s2);
    constexpr double deg = 180.0 / std::numbers::pi;
    // 2 asin(c/2) <= (pi/2) c: the cheap bound first, then the angles themselves.
    if (std::numbers::pi / 2 * (c1 + c2) * deg < room) return true;
    auto angle = [](double c) { return 2 * std::asin(std::min(1.0, c / 2)); };
    return (angle(c1) + angle(c2)) * deg < room;
  }
  /// The pose of frames `f`, whose clearance `deg` was computed, becomes the reference.
  void reference(const LinkFrames& f, double deg) {
    have_ = true;
    ref_deg_ = deg;
    ref_ = f;
  }

 private:
  /// Far above the rounding of a clearance (about 1e-13 deg) and of the frames (1e-15).
  static constexpr double kMarginDeg = 1e-9;
  bool have_ = false;
  double ref_deg_ = 0;
  LinkFrames ref_;
};

}  // namespace spm
