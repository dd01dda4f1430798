// Inverse kinematics, Jacobian J = B^-1 A, conditioning and passive joint rates of the
// spherical 3-RRR (docs/CONVENTIONS.md section 3; paper eqs. 2-4).
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>

#include "spm/ad.hpp"
#include "spm/model.hpp"

namespace spm {

/// Outcome of a kinematic computation; `leg` (0-based) names the leg where it applies.
enum class KinStatus { Ok, NoIkRoot, SerialSingularity, ParallelSingularity };
const char* to_string(KinStatus s);

/// Per-evaluation workspace (Pinocchio's Data): every field is fixed-size, so no algorithm
/// below allocates. Each algorithm documents the fields it fills.
template <class S>
struct DataTpl {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  using Mat3 = Eigen::Matrix<S, 3, 3>;

  explicit DataTpl(const ModelTpl<S>& /*model*/) {}

  // inverse_kinematics
  Mat3 Rp;                             ///< platform orientation
  std::array<Vec3, 3> v, w;            ///< platform and intermediate axes, base frame
  std::array<Vec3, 3> n_prox, n_dist;  ///< in-plane normals: proximal (cos th x + sin th y), distal
  Vec3 cos_theta, sin_theta, theta;    ///< actuated joint angles, rad
  Vec3 Bdiag;                          ///< B_ii = (u_i x w_i) . v_i = mode_i sqrt(A^2+B^2-C^2)
  KinStatus ik_status = KinStatus::Ok;
  int ik_leg = -1;
  // jacobian
  Mat3 A;                        ///< rows (w_i x v_i)^T
  Mat3 Ainv;                     ///< A^-1 (columns c_i = a_j x a_k / det A)
  Mat3 J;                        ///< B^-1 A
  std::array<Vec3, 3> uxw, vxu;  ///< u_i x w_i and v_i x u_i
  S detA;                        ///< det A
  Vec3 serial_measure;           ///< |B_ii| / (sin a1 sin a2), in [0, 1]
  S parallel_measure;            ///< |det A| / sin(a2)^3, in [0, 1]
  // condition_number
  S cond;  ///< kappa(J), 2-norm
  // rates
  Vec3 omega, omegadot;                ///< platform angular velocity and acceleration, base frame
  Vec3 thetadot, phi2dot, phi3dot;     ///< actuated and passive joint rates, rad/s
  Vec3 thetaddot, phi2ddot, phi3ddot;  ///< and accelerations, rad/s^2
  // inverse_dynamics / dynamics_split (dynamics.hpp)
  Vec3 tau;                         ///< actuator torques, N m
  Vec3 tau_acc, tau_vel, tau_grav;  ///< the paper's split (eq. 15)
};

/// Closed-form largest eigenvalue of a symmetric 3x3 matrix. The trigonometric form loses half
/// the digits where the largest eigenvalue is (nearly) double (r -> -1: acos has an infinite
/// slope there, so an O(eps) error in r becomes O(sqrt(eps)) in lambda); a symmetric mechanism's
/// J J^T has such a pair at the home pose. There the double version takes the backward-stable
/// eigensolver instead (error O(eps ||M||) whatever the multiplicity).
template <class S>
S largest_eigenvalue_sym3(const Eigen::Matrix<S, 3, 3>& M) {
  using std::acos;
  using std::cos;
  using std::sqrt;
  const S q = M.trace() / S(3);
  const S p1 = M(0, 1) * M(0, 1) + M(0, 2) * M(0, 2) + M(1, 2) * M(1, 2);
  const S d0 = M(0, 0) - q, d1 = M(1, 1) - q, d2 = M(2, 2) - q;
  const S p2 = d0 * d0 + d1 * d1 + d2 * d2 + S(2) * p1;
  if (!(p2 > S(0))) return q;
  const S p = sqrt(p2 / S(6));
  Eigen::Matrix<S, 3, 3> Bm = M;
  Bm.diagonal().array() -= q;
  S r = Bm.determinant() / (S(2) * p * p * p);
  if (r > S(1)) r = S(1);
  if (r < S(-1)) r = S(-1);
  if constexpr (std::is_same_v<S, double>) {
    // closed-form error ~ p eps / sqrt(1 + r): below 1e-13 p outside this band
    constexpr double kNearDouble = 1e-6;
    if (r < -1.0 + kNearDouble)
      return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M, Eigen::EigenvaluesOnly)
          .eigenvalues()[2];
  }
  return q + S(2) * p * cos(acos(r) / S(3));
}

/// The unit vectors v whose v^T dM v give the derivative of the largest eigenvalue `lambda` of
/// the symmetric V (largest_eigenvalue_sym3 of duals below, and gradient.cpp's lane copy): one
/// for a well separated eigenvalue, the largest column of adj(V - lambda I) (cross products of
/// its rows, |column| ~ the product of the two gaps); otherwise the eigensolver's eigenvectors
/// of the largest eigenvalue, with `share` = 1 / their count (a repeated eigenvalue's
/// derivative is the mean over its eigenspace).
struct LargestEigenDirections {
  std::array<Eigen::Vector3d, 3> v;
  int count = 1;
  bool separated = true;  ///< one direction, from the adjugate: the derivative is v^T dM v
  double share = 1;       ///< else the derivative is share * sum of v^T dM v
};
inline LargestEigenDirections largest_eigen_directions(const Eigen::Matrix3d& V, double lambda) {
  LargestEigenDirections e;
  // Cross products of the rows of V - lambda I: columns of its adjugate, parallel to v.
  Eigen::Matrix3d A = V;
  A.diagonal().array() -= lambda;
  const Eigen::Vector3d c[3] = {A.row(0).cross(A.row(1)), A.row(0).cross(A.row(2)),
                                A.row(1).cross(A.row(2))};
  int best = 0;
  for (int i = 1; i < 3; ++i)
    if (c[i].squaredNorm() > c[best].squaredNorm()) best = i;
  // v's error ~ eps ||M||^2 / |c|: below 1e-10 when |c| > 1e-6 ||M||^2.
  constexpr double kSeparated = 1e-6;
  const double scale = V.squaredNorm();
  if (c[best].norm() > kSeparated * scale) {
    e.v[0] = c[best].normalized();
    return e;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(V);  // eigenvalues ascending
  const Eigen::Vector3d& lam = es.eigenvalues();
  constexpr double kRepeatedRel = 1e-9;  // eigenvector accuracy ~ eps / gap stays <= 1e-7
  const double tol = kRepeatedRel * std::max(std::abs(lam[0]), std::abs(lam[2]));
  int first = 2;
  while (first > 0 && lam[2] - lam[first - 1] <= tol) --first;
  e.separated = false;
  e.count = 3 - first;
  e.share = 1.0 / static_cast<double>(e.count);
  for (int j = 0; j < e.count; ++j)
    e.v[static_cast<std::size_t>(j)] = es.eigenvectors().col(first + j);
  return e;
}

/// The same eigenvalue of a matrix of design duals: the value from the closed form above (so it
/// equals the double path's to the bit), the derivatives from first-order perturbation theory,
/// d lambda = v^T dM v with largest_eigen_directions' v. The closed form's derivative, through
/// acos at r = +-1, is infinite or cut to 0 wherever two eigenvalues coincide, which a
/// symmetric mechanism's Jacobian does at the home pose (phi = 0: one axial and a double
/// transverse eigenvalue). Where the largest eigenvalue is repeated (to a relative 1e-9), the
/// derivative is the mean of v^T dM v over its eigenspace: exact for perturbations that keep
/// the multiplicity, as design changes do at the home pose (three identical legs: dM is a
/// multiple of the identity on the eigenspace).
template <int N>
ad::Dual<double, N> largest_eigenvalue_sym3(const Eigen::Matrix<ad::Dual<double, N>, 3, 3>& M) {
  Eigen::Matrix3d V;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) V(i, j) = M(i, j).v;
  const double lambda = largest_eigenvalue_sym3<double>(V);
  ad::Dual<double, N> r(lambda);
  auto directional = [&](const Eigen::Vector3d& v, int k) {
    double d = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) d += v[i] * M(i, j).d[static_cast<std::size_t>(k)] * v[j];
    return d;
  };
  const LargestEigenDirections e = largest_eigen_directions(V, lambda);
  for (int k = 0; k < N; ++k) {
    if (e.separated) {
      r.d[static_cast<std::size_t>(k)] = directional(e.v[0], k);
      continue;
    }
    double d = 0;
    for (int j = 0; j < e.count; ++j) d += directional(e.v[static_cast<std::size_t>(j)], k);
    r.d[static_cast<std::size_t>(k)] = e.share * d;
  }
  return r;
}

/// Platform axes only: fills data.Rp and data.v.
template <class S>
void platform_axes(const ModelTpl<S>& model, DataTpl<S>& data,
                   const std::type_identity_t<Eigen::Matrix<S, 3, 3>>& Rp) {
  data.Rp = Rp;
  for (int i = 0; i < 3; ++i) data.v[i] = Rp * model.v0[i];
}

/// Inverse kinematics of one leg for orientation Rp: the root of working mode `mode`.
/// Closure A cos(theta) + B sin(theta) + C = 0 (docs/CONVENTIONS.md section 3); with s =
/// sqrt(A^2+B^2-C^2) the root of mode m has cos = (-A C + m B s)/(A^2+B^2), sin = (-B C - m A
/// s)/(A^2+B^2) and (u x w) . v = m s. Returns NoIkRoot when A^2 + B^2 < C^2, SerialSingularity
/// when the two roots coincide (s = 0, the mode is not defined).
template <class S>
KinStatus leg_ik(const ModelTpl<S>& model, int i,
                 const std::type_identity_t<Eigen::Matrix<S, 3, 1>>& v, int mode, S& cos_theta,
                 S& sin_theta, S& Bii) {
  using std::sqrt;
  const S a = model.s_a1 * model.x[i].dot(v);
  const S b = model.s_a1 * model.y[i].dot(v);
  const S c = model.c_a1 * model.u[i].dot(v) - model.c_a2;
  const S r2 = a * a + b * b;
  const S disc = r2 - c * c;
  if (!(disc >= S(0))) return KinStatus::NoIkRoot;
  if (!(disc > S(0))) return KinStatus::SerialSingularity;
  const S s = sqrt(disc);
  const S m = S(mode);
  cos_theta = (-a * c + m * b * s) / r2;
  sin_theta = (-b * c - m * a * s) / r2;
  Bii = m * s;
  return KinStatus::Ok;
}

/// Both IK roots of leg i (index 0: mode +1, index 1: mode -1). False when there is no root.
template <class S>
bool leg_ik_roots(const ModelTpl<S>& model, int i,
                  const std::type_identity_t<Eigen::Matrix<S, 3, 3>>& Rp, std::array<S, 2>& theta) {
  using std::atan2;
  const Eigen::Matrix<S, 3, 1> v = Rp * model.v0[i];
  for (int k = 0; k < 2; ++k) {
    S c, s, b;
    if (leg_ik(model, i, v, k == 0 ? 1 : -1, c, s, b) != KinStatus::Ok) return false;
    theta[k] = atan2(s, c);
  }
  return true;
}

/// Inverse kinematics in the model's working modes without the angles themselves (no trig).
/// Fills Rp, v, w, n_prox, n_dist, cos_theta, sin_theta, Bdiag, ik_status, ik_leg.
template <class S>
KinStatus inverse_kinematics_axes(const ModelTpl<S>& model, DataTpl<S>& data,
                                  const std::type_identity_t<Eigen::Matrix<S, 3, 3>>& Rp) {
  platform_axes(model, data, Rp);
  data.ik_status = KinStatus::Ok;
  data.ik_leg = -1;
  for (int i = 0; i < 3; ++i) {
    const KinStatus st = leg_ik(model, i, data.v[i], model.mode[i], data.cos_theta[i],
                                data.sin_theta[i], data.Bdiag[i]);
    if (st != KinStatus::Ok) {
      data.ik_status = st;
      data.ik_leg = i;
      return st;
    }
    data.n_prox[i] = data.cos_theta[i] * model.x[i] + data.sin_theta[i] * model.y[i];
    data.w[i] = model.c_a1 * model.u[i] + model.s_a1 * data.n_prox[i];
    data.n_dist[i] = (data.v[i] - model.c_a2 * data.w[i]) / model.s_a2;
  }
  return KinStatus::Ok;
}

/// theta_i = atan2(sin_theta_i, cos_theta_i) after inverse_kinematics_axes(). Fills theta.
template <class S>
void joint_angles(const ModelTpl<S>& /*model*/, DataTpl<S>& data) {
  using std::atan2;
  for (int i = 0; i < 3; ++i) data.theta[i] = atan2(data.sin_theta[i], data.cos_theta[i]);
}

/// Inverse kinematics in the model's working modes: inverse_kinematics_axes() and
/// joint_angles(). Fills Rp, v, w, n_prox, n_dist, cos_theta, sin_theta, theta, Bdiag,
/// ik_status, ik_leg. Returns ik_status.
template <class S>
KinStatus inverse_kinematics(const ModelTpl<S>& model, DataTpl<S>& data,
                             const std::type_identity_t<Eigen::Matrix<S, 3, 3>>& Rp) {
  const KinStatus st = inverse_kinematics_axes(model, data, Rp);
  if (st == KinStatus::Ok) joint_angles(model, data);
  return st;
}

/// Jacobian after inverse_kinematics. Fills A, Ainv, detA, J, uxw, vxu, serial_measure,
/// parallel_measure.
template <class S>
void jacobian(const ModelTpl<S>& model, DataTpl<S>& data) {
  using std::abs;
  for (int i = 0; i < 3; ++i) {
    data.A.row(i) = data.w[i].cross(data.v[i]).transpose();
    data.uxw[i] = model.u[i].cross(data.w[i]);
    data.vxu[i] = data.v[i].cross(model.u[i]);
    data.serial_measure[i] = abs(data.Bdiag[i]) / (model.s_a1 * model.s_a2);
    data.J.row(i) = data.A.row(i) / data.Bdiag[i];
  }
  const Eigen::Matrix<S, 3, 1> a0 = data.A.row(0), a1 = data.A.row(1), a2 = data.A.row(2);
  data.Ainv.col(0) = a1.cross(a2);
  data.Ainv.col(1) = a2.cross(a0);
  data.Ainv.col(2) = a0.cross(a1);
  data.detA = a0.dot(data.Ainv.col(0));
  data.Ainv /= data.detA;
  data.parallel_measure = abs(data.detA) / (model.s_a2 * model.s_a2 * model.s_a2);
}

/// 2-norm condition number of J after jacobian(): kappa^2 = lambda_max(J J^T) lambda_max((J
/// J^T)^-1), both largest eigenvalues, so kappa keeps full relative precision. Fills cond.
template <class S>
S condition_number(const ModelTpl<S>& /*model*/, DataTpl<S>& data) {
  using std::sqrt;
  Eigen::Matrix<S, 3, 3> JJt, JJt_inv;
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) {
      JJt(i, j) = JJt(j, i) = data.A.row(i).dot(data.A.row(j)) / (data.Bdiag[i] * data.Bdiag[j]);
      JJt_inv(i, j) = JJt_inv(j, i) =
          data.Ainv.col(i).dot(data.Ainv.col(j)) * (data.Bdiag[i] * data.Bdiag[j]);
    }
  data.cond = sqrt(largest_eigenvalue_sym3(JJt) * largest_eigenvalue_sym3(JJt_inv));
  if (data.cond < S(1)) data.cond = S(1);  // rounding at an isotropic pose
  return data.cond;
}

/// Actuated and passive joint rates and accelerations after jacobian():
/// omega = thetadot u + phi2dot w + phi3dot v (paper eqs. 2-3), w turning with the proximal
/// link and v with the platform. Fills omega, omegadot, thetadot, phi2dot, phi3dot,
/// thetaddot, phi2ddot, phi3ddot.
template <class S>
void rates(const ModelTpl<S>& model, DataTpl<S>& data,
           const std::type_identity_t<Eigen::Matrix<S, 3, 1>>& omega,
           const std::type_identity_t<Eigen::Matrix<S, 3, 1>>& omegadot) {
  data.omega = omega;
  data.omegadot = omegadot;
  for (int i = 0; i < 3; ++i) {
    const S invB = S(1) / data.Bdiag[i];
    const Eigen::Matrix<S, 3, 1> a = data.A.row(i).transpose();
    data.thetadot[i] = a.dot(omega) * invB;
    data.phi2dot[i] = data.vxu[i].dot(omega) * invB;
    data.phi3dot[i] = data.uxw[i].dot(omega) * invB;
    // d/dt of the sum: thetaddot u + phi2ddot w + phi3ddot v = omegadot - phi2dot wdot - phi3dot
    // vdot
    const Eigen::Matrix<S, 3, 1> b = omegadot - data.phi2dot[i] * data.thetadot[i] * data.uxw[i] -
                                     data.phi3dot[i] * omega.cross(data.v[i]);
    data.thetaddot[i] = a.dot(b) * invB;
    data.phi2ddot[i] = data.vxu[i].dot(b) * invB;
    data.phi3ddot[i] = data.uxw[i].dot(b) * invB;
  }
  (void)model;
}

}  // namespace spm
