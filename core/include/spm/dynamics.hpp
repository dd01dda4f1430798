// Inverse dynamics by virtual power in angular velocities (docs/CONVENTIONS.md section 5):
//   J^T tau = sum_k S_k^T (I_k omegadot_k + omega_k x I_k omega_k - c_k x m_k g),
// and the paper's split of eq. (15) into acceleration, velocity and gravity terms. The platform
// body carries the payload (section 8: ModelTpl::carried_inertia about O, its weight m_L g at
// c_L), and actuator i's inertia I_a,i about u_i joins proximal link i (the projection p_i
// gains I_a,i thetaddot_i: ModelTpl::proximal_axial_inertia). Without payload and actuator
// inertia every added term is an exact zero: the torques are those of the bare mechanism to
// the bit.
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

/// I_C x in the base frame for the carried body (platform and payload), I_C = Rp
/// carried_inertia Rp^T.
template <class S>
Eigen::Matrix<S, 3, 1> carried_inertia_times(const ModelTpl<S>& model, const DataTpl<S>& data,
                                             const Eigen::Matrix<S, 3, 1>& x) {
  return data.Rp * (model.carried_inertia * (data.Rp.transpose() * x));
}

/// The gravity moments -c_k x m_k g = m_k g x c_k after inverse_kinematics(): carried body h_P
/// (the platform's m_P g x Rp c_P plus the payload's m_L g x Rp c_L, two terms so that a zero
/// payload adds an exact zero), distal links h_d and the proximal links' projections p_i = u_i .
/// (m_1 g x c_1i). The one place gravity enters: inverse_dynamics adds them to the inertial
/// moments, dynamics_split projects them alone (tau_grav).
template <class S>
void gravity_moments(const ModelTpl<S>& model, const DataTpl<S>& data, Eigen::Matrix<S, 3, 1>& h_P,
                     std::array<Eigen::Matrix<S, 3, 1>, 3>& h_d, Eigen::Matrix<S, 3, 1>& p) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  const Vec3 mg_P = model.platform_mass * model.gravity;
  const Vec3 mg_1 = model.proximal.mass * model.gravity;
  const Vec3 mg_2 = model.distal.mass * model.gravity;
  const Vec3 mg_L = model.payload_mass * model.gravity;
  h_P = mg_P.cross(data.Rp * model.platform_com) + mg_L.cross(data.Rp * model.payload_com);
  for (int i = 0; i < 3; ++i) {
    h_d[i] = mg_2.cross(model.distal.com(data.w[i], data.n_dist[i]));
    p[i] = model.u[i].dot(mg_1.cross(model.proximal.com(model.u[i], data.n_prox[i])));
  }
}

/// The carried body's gyroscopic moment Omega x I_C Omega in the platform frame (Omega = Rp^T
/// omega, I_C = carried_inertia), after rates().
template <class S>
Eigen::Matrix<S, 3, 1> platform_gyroscopic(const ModelTpl<S>& model, const DataTpl<S>& data) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  const Vec3 Omega = data.Rp.transpose() * data.omega;
  const Vec3 IO = model.carried_inertia * Omega;
  return Omega.cross(IO);
}

/// Angular velocity of distal link i, omega_2 = thetadot u + phi2dot w, after rates().
template <class S>
Eigen::Matrix<S, 3, 1> distal_rate(const ModelTpl<S>& model, const DataTpl<S>& data, int i) {
  return data.thetadot[i] * model.u[i] + data.phi2dot[i] * data.w[i];
}

/// The velocity product in distal link i's angular acceleration: w turns with the proximal
/// link, phi2dot wdot = phi2dot thetadot (u x w). After rates().
template <class S>
Eigen::Matrix<S, 3, 1> distal_transport(const DataTpl<S>& data, int i) {
  return (data.phi2dot[i] * data.thetadot[i]) * data.uxw[i];
}
}  // namespace detail

/// Total actuator torques after rates(). Fills tau.
template <class S>
const Eigen::Matrix<S, 3, 1>& inverse_dynamics(const ModelTpl<S>& model, DataTpl<S>& data) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  Vec3 g_P, g_p;
  std::array<Vec3, 3> g_d;
  detail::gravity_moments(model, data, g_P, g_d, g_p);
  const Vec3 Omegadot = data.Rp.transpose() * data.omegadot;
  const Vec3 h_P =
      data.Rp * (model.carried_inertia * Omegadot + detail::platform_gyroscopic(model, data)) + g_P;
  std::array<Vec3, 3> h_d;
  Vec3 p;
  for (int i = 0; i < 3; ++i) {
    const Vec3& u = model.u[i];
    const Vec3& w = data.w[i];
    const Vec3 om2 = detail::distal_rate(model, data, i);
    const Vec3 om2dot =
        data.thetaddot[i] * u + data.phi2ddot[i] * w + detail::distal_transport(data, i);
    const Vec3 I_om2 = model.distal.inertia_times(w, data.n_dist[i], om2);
    h_d[i] = model.distal.inertia_times(w, data.n_dist[i], om2dot) + om2.cross(I_om2) + g_d[i];
    p[i] = model.proximal_axial_inertia[i] * data.thetaddot[i] + g_p[i];
  }
  data.tau = detail::project(data, h_P, h_d, p);
  return data.tau;
}

/// The paper's split after rates(), with accel = G_T xddot (the part of omegadot due to the
/// Euler accelerations; the rest, omegadot - accel = Gdot_T xdot, is quadratic in the rates):
///   tau_acc = (J_x^T)^-1 M(x) xddot = J^-T M_omega accel,
///   tau_vel = (J_x^T)^-1 c(x, xdot): the virtual power of the velocity terms alone, i.e. the
///     gyroscopic moments omega_k x I_k omega_k, the velocity products in the bodies'
///     angular accelerations (those of the passive joints, phi2dot wdot, phi3dot vdot) and the
///     inertia times Gdot_T xdot,
///   tau_grav = (J_x^T)^-1 F(x) = J^-T F_omega, from detail::gravity_moments as in
///     inverse_dynamics.
/// Each term has its own formula (none is a remainder), so tau_acc + tau_vel + tau_grav = tau
/// holds to rounding as a check, and tau_vel = 0 exactly at rest (omega = 0, omegadot =
/// accel). Fills tau_acc, tau_vel, tau_grav; does not read tau. Meaningful only where
/// sin(phi) != 0.
template <class S>
void dynamics_split(const ModelTpl<S>& model, DataTpl<S>& data,
                    const std::type_identity_t<Eigen::Matrix<S, 3, 1>>& accel) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  std::array<Vec3, 3> h_d;
  Vec3 h_P, p;
  // Gravity
  detail::gravity_moments(model, data, h_P, h_d, p);
  data.tau_grav = detail::project(data, h_P, h_d, p);
  // Acceleration: M_omega applied to accel, through the same velocity maps S_k
  h_P = detail::carried_inertia_times(model, data, accel);
  for (int i = 0; i < 3; ++i) {
    const S invB = S(1) / data.Bdiag[i];
    const S th = data.A.row(i).dot(accel) * invB;
    const S ph2 = data.vxu[i].dot(accel) * invB;
    h_d[i] = model.distal.inertia_times(data.w[i], data.n_dist[i],
                                        Vec3(th * model.u[i] + ph2 * data.w[i]));
    p[i] = model.proximal_axial_inertia[i] * th;
  }
  data.tau_acc = detail::project(data, h_P, h_d, p);
  // Velocity: the inertia times the rates' share of omegadot, its joint accelerations from
  // rates()' closure with the velocity products, plus the gyroscopic moments.
  const Vec3 omegadot_vel = data.omegadot - accel;  // Gdot_T xdot
  h_P = data.Rp * (model.carried_inertia * (data.Rp.transpose() * omegadot_vel) +
                   detail::platform_gyroscopic(model, data));
  for (int i = 0; i < 3; ++i) {
    const S invB = S(1) / data.Bdiag[i];
    const Vec3& u = model.u[i];
    const Vec3& w = data.w[i];
    const Vec3 b = omegadot_vel - detail::distal_transport(data, i) -
                   data.phi3dot[i] * data.omega.cross(data.v[i]);
    const S th = data.A.row(i).dot(b) * invB;
    const S ph2 = data.vxu[i].dot(b) * invB;
    const Vec3 om2 = detail::distal_rate(model, data, i);
    const Vec3 om2dot = th * u + ph2 * w + detail::distal_transport(data, i);
    const Vec3 I_om2 = model.distal.inertia_times(w, data.n_dist[i], om2);
    h_d[i] = model.distal.inertia_times(w, data.n_dist[i], om2dot) + om2.cross(I_om2);
    p[i] = model.proximal_axial_inertia[i] * th;
  }
  data.tau_vel = detail::project(data, h_P, h_d, p);
}

/// Kinetic energy of all moving bodies (the carried body, platform and payload; the links; the
/// actuators' I_a,i thetadot_i^2 / 2) after rates(), J.
template <class S>
S kinetic_energy(const ModelTpl<S>& model, const DataTpl<S>& data) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  const Vec3 Omega = data.Rp.transpose() * data.omega;
  S T = Omega.dot(model.carried_inertia * Omega);
  for (int i = 0; i < 3; ++i) {
    T += model.proximal_axial_inertia[i] * data.thetadot[i] * data.thetadot[i];
    const Vec3 om2 = data.thetadot[i] * model.u[i] + data.phi2dot[i] * data.w[i];
    T += om2.dot(model.distal.inertia_times(data.w[i], data.n_dist[i], om2));
  }
  return T / S(2);
}

/// Potential energy -sum m_k g . c_k (the payload's with the platform's) after
/// inverse_kinematics(), J (zero at O).
template <class S>
S potential_energy(const ModelTpl<S>& model, const DataTpl<S>& data) {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  Vec3 mc = model.platform_mass * (data.Rp * model.platform_com) +
            model.payload_mass * (data.Rp * model.payload_com);
  for (int i = 0; i < 3; ++i)
    mc += model.proximal.mass * model.proximal.com(model.u[i], data.n_prox[i]) +
          model.distal.mass * model.distal.com(data.w[i], data.n_dist[i]);
  return -model.gravity.dot(mc);
}

}  // namespace spm
