// Inverse dynamics by virtual power in angular velocities (SPEC.md section 5):
//   J^T tau = sum_k S_k^T (I_k omegadot_k + omega_k x I_k omega_k - c_k x m_k g),
// and the paper's split of eq. (15) into acceleration, velocity and gravity terms.
#pragma once

#include <Eigen/Core>
#include <array>
#include <type_traits>

#include "spm/kinematics.hpp"
#include "spm/model.hpp"

namespace spm {

namespace detail {
/// tau from the per-body moments: platform h_P (S = I), distal links h_d (omega_d = omega -
/// phi3dot v, so S_d^T h = h - (u x w)(v . h)/B_ii) and the proximal projections p_i = u_i . h
/// (omega_1 = thetadot_i u_i). Solves J^T tau = q + J^T p, i.e. tau = B A^-T q + p.
template <class S>
Eigen::Matrix<S, 3, 1> project(const DataTpl<S>& data, const Eigen::Matrix<S, 3, 1>& h_P,
                               const std::array<Eigen::Matrix<S, 3, 1>, 3>& h_d,
                               const Eigen::Matrix<S, 3, 1>& p) {
  Eigen::Matrix<S, 3, 1> q = h_P;
  for (int i = 0; i < 3; ++i) q += h_d[i] - data.uxw[i] * (data.v[i].dot(h_d[i]) / data.Bdiag[i]);
  Eigen::Matrix<S, 3, 1> tau;
  for (int i = 0; i < 3; ++i) tau[i] = data.Bdiag[i] * data.Ainv.col(i).dot(q) + p[i];
  return tau;
}

template <class S>
Eigen::Matrix<S, 3, 1> platform_inertia_times(const ModelTpl<S>& model, const DataTpl<S>& data,
                                              const Eigen::Matrix<S, 3, 1>& x) {
  return data.Rp * model.platform_inertia.cwiseProduct(data.Rp.transpose() * x);
}
}  // namespace detail

/// Total actuator torques after rates(). Fills tau.
template <class S>
const Eigen::Matrix<S, 3, 1>& inverse_dynamics(const ModelTpl<S>& model, DataTpl<S>& data) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  const Vec3 Omega = data.Rp.transpose() * data.omega;
  const Vec3 Omegadot = data.Rp.transpose() * data.omegadot;
  const Vec3 IO = model.platform_inertia.cwiseProduct(Omega);
  const Vec3 mg_P = model.platform_mass * model.gravity;
  const Vec3 h_P = data.Rp * (model.platform_inertia.cwiseProduct(Omegadot) + Omega.cross(IO)) +
                   mg_P.cross(data.Rp * model.platform_com);
  std::array<Vec3, 3> h_d;
  Vec3 p;
  const Vec3 mg_1 = model.proximal.mass * model.gravity;
  const Vec3 mg_2 = model.distal.mass * model.gravity;
  const S J_uu = model.proximal.inertia_ee();
  for (int i = 0; i < 3; ++i) {
    const Vec3& u = model.u[i];
    const Vec3& w = data.w[i];
    const Vec3 om2 = data.thetadot[i] * u + data.phi2dot[i] * w;
    const Vec3 om2dot = data.thetaddot[i] * u + data.phi2ddot[i] * w +
                        (data.phi2dot[i] * data.thetadot[i]) * data.uxw[i];
    const Vec3 I_om2 = model.distal.inertia_times(w, data.n_dist[i], om2);
    h_d[i] = model.distal.inertia_times(w, data.n_dist[i], om2dot) + om2.cross(I_om2) +
             mg_2.cross(model.distal.com(w, data.n_dist[i]));
    p[i] = J_uu * data.thetaddot[i] + u.dot(mg_1.cross(model.proximal.com(u, data.n_prox[i])));
  }
  data.tau = detail::project(data, h_P, h_d, p);
  return data.tau;
}

/// The paper's split after inverse_dynamics(), with accel = G_T xddot (the part of omegadot
/// due to the Euler accelerations): tau_acc = (J_x^T)^-1 M(x) xddot = J^-T M_omega G_T xddot,
/// tau_grav = (J_x^T)^-1 F(x) = J^-T F_omega, tau_vel = tau - tau_acc - tau_grav (the
/// (J_x^T)^-1 c term). Fills tau_acc, tau_vel, tau_grav. Meaningful only where sin(phi) != 0.
template <class S>
void dynamics_split(const ModelTpl<S>& model, DataTpl<S>& data,
                    const std::type_identity_t<Eigen::Matrix<S, 3, 1>>& accel) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  std::array<Vec3, 3> h_d;
  Vec3 p;
  // Gravity
  const Vec3 mg_1 = model.proximal.mass * model.gravity;
  const Vec3 mg_2 = model.distal.mass * model.gravity;
  const Vec3 h_Pg = (model.platform_mass * model.gravity).cross(data.Rp * model.platform_com);
  for (int i = 0; i < 3; ++i) {
    h_d[i] = mg_2.cross(model.distal.com(data.w[i], data.n_dist[i]));
    p[i] = model.u[i].dot(mg_1.cross(model.proximal.com(model.u[i], data.n_prox[i])));
  }
  data.tau_grav = detail::project(data, h_Pg, h_d, p);
  // Acceleration: M_omega applied to accel, through the same velocity maps S_k
  const S J_uu = model.proximal.inertia_ee();
  const Vec3 h_Pa = detail::platform_inertia_times(model, data, accel);
  for (int i = 0; i < 3; ++i) {
    const S invB = S(1) / data.Bdiag[i];
    const S th = data.A.row(i).dot(accel) * invB;
    const S ph2 = data.vxu[i].dot(accel) * invB;
    h_d[i] = model.distal.inertia_times(data.w[i], data.n_dist[i],
                                        Vec3(th * model.u[i] + ph2 * data.w[i]));
    p[i] = J_uu * th;
  }
  data.tau_acc = detail::project(data, h_Pa, h_d, p);
  data.tau_vel = data.tau - data.tau_acc - data.tau_grav;
}

/// Kinetic energy of all moving bodies after rates(), J.
template <class S>
S kinetic_energy(const ModelTpl<S>& model, const DataTpl<S>& data) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  const Vec3 Omega = data.Rp.transpose() * data.omega;
  S T = Omega.dot(model.platform_inertia.cwiseProduct(Omega));
  for (int i = 0; i < 3; ++i) {
    T += model.proximal.inertia_ee() * data.thetadot[i] * data.thetadot[i];
    const Vec3 om2 = data.thetadot[i] * model.u[i] + data.phi2dot[i] * data.w[i];
    T += om2.dot(model.distal.inertia_times(data.w[i], data.n_dist[i], om2));
  }
  return T / S(2);
}

/// Potential energy -sum m_k g . c_k after inverse_kinematics(), J (zero at O).
template <class S>
S potential_energy(const ModelTpl<S>& model, const DataTpl<S>& data) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  Vec3 mc = model.platform_mass * (data.Rp * model.platform_com);
  for (int i = 0; i < 3; ++i)
    mc += model.proximal.mass * model.proximal.com(model.u[i], data.n_prox[i]) +
          model.distal.mass * model.distal.com(data.w[i], data.n_dist[i]);
  return -model.gravity.dot(mc);
}

}  // namespace spm
