// Independent check formulation: the paper's Lagrange equations in Euler coordinates
// x = (psi, phi, delta) (eqs. 10-15): M(x) xddot + c(x, xdot) + F(x) = J_x^T tau, J_x = dtheta/dx.
// T(x, xdot) and V(x) are built from body rotation matrices E_k(x) (no passive-rate formulas,
// no virtual power) and differentiated exactly by nested forward-mode AD.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <array>

#include "spm/ad.hpp"
#include "spm/euler.hpp"
#include "spm/kinematics.hpp"
#include "spm/model.hpp"

namespace spm::lagrange {

template <class S>
using Vec3T = Eigen::Matrix<S, 3, 1>;
template <class S>
using Mat3T = Eigen::Matrix<S, 3, 3>;

/// Rotations body -> base of the 7 moving bodies at Euler angles x: 0..2 proximal links
/// (columns u, n_prox, u x n_prox), 3..5 distal links (w, n_dist, w x n_dist), 6 platform (Rp).
/// Also the actuated angles theta. False if some leg has no IK root.
template <class S>
bool body_frames(const ModelTpl<S>& model, const Vec3T<S>& x, std::array<Mat3T<S>, 7>& E,
                 Vec3T<S>* theta = nullptr) {
  using std::atan2;
  const Mat3T<S> Rp = rotation_zxz(x[0], x[1], x[2]);
  for (int i = 0; i < 3; ++i) {
    const Vec3T<S> v = Rp * model.v0[i];
    S c, s, b;
    if (leg_ik(model, i, v, model.mode[i], c, s, b) != KinStatus::Ok) return false;
    const Vec3T<S> n1 = c * model.x[i] + s * model.y[i];
    const Vec3T<S> w = model.c_a1 * model.u[i] + model.s_a1 * n1;
    const Vec3T<S> n2 = (v - model.c_a2 * w) / model.s_a2;
    E[i].col(0) = model.u[i];
    E[i].col(1) = n1;
    E[i].col(2) = model.u[i].cross(n1);
    E[3 + i].col(0) = w;
    E[3 + i].col(1) = n2;
    E[3 + i].col(2) = w.cross(n2);
    if (theta) (*theta)[i] = atan2(s, c);
  }
  E[6] = Rp;
  return true;
}

/// Body-frame inertia about O, centre of mass and mass of body k (numbering of body_frames),
/// with what the bodies carry and drive (docs/CONVENTIONS.md section 8): the platform body is
/// the platform and the payload as one rigid body (their total mass, their common centre of
/// mass, the platform's diagonal inertia plus the payload's moved to O by the parallel axis
/// theorem); proximal link k carries actuator k's rotor, I_a,k e1 e1^T (e1 = u_k, the frame's
/// first column).
template <class S>
void body_constants(const ModelTpl<S>& model, int k, Mat3T<S>& I0, Vec3T<S>& c0, S& m) {
  const DesignParamsTpl<S>& p = model.params();
  if (k == 6) {
    const S mP = model.platform_mass, mL = p.payload_mass;
    const Vec3T<S> cP = model.platform_com, cL = p.payload_com;
    const Mat3T<S> IL = (p.payload_inertia + p.payload_inertia.transpose()) / S(2);
    m = mP + mL;
    c0 = (mP * cP + mL * cL) / m;
    Mat3T<S> shift = -cL * cL.transpose();
    shift.diagonal().array() += cL.dot(cL);
    I0 = Mat3T<S>(model.platform_inertia.asDiagonal()) + IL + mL * shift;
    return;
  }
  const ArcTpl<S>& arc = k < 3 ? model.proximal : model.distal;
  const Vec3T<S> e1(S(1), S(0), S(0)), e2(S(0), S(1), S(0));
  I0 = arc.inertia(e1, e2);
  if (k < 3) I0(0, 0) += p.actuator_inertia[static_cast<std::size_t>(k)];
  c0 = arc.com(e1, e2);
  m = arc.mass;
}

/// Kinetic energy T(x, xdot): body angular velocities from Edot = dE/dx . xdot (forward AD),
/// Omega_k = vee(E_k^T Edot_k), T = sum 1/2 Omega_k^T I0_k Omega_k.
template <class S>
S kinetic_energy(const ModelTpl<S>& model, const Vec3T<S>& x, const Vec3T<S>& xdot, bool* ok) {
  using D = ad::Dual<S, 1>;
  const ModelTpl<D> md(model.params().template cast<D>(), true);
  Vec3T<D> X;
  for (int j = 0; j < 3; ++j) {
    X[j] = D(x[j]);
    X[j].d[0] = xdot[j];
  }
  std::array<Mat3T<D>, 7> E;
  *ok = body_frames(md, X, E);
  if (!*ok) return S(0);
  S T(0);
  for (int k = 0; k < 7; ++k) {
    Mat3T<S> R, Rdot;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        R(r, c) = E[k](r, c).v;
        Rdot(r, c) = E[k](r, c).d[0];
      }
    const Mat3T<S> W = R.transpose() * Rdot;  // skew: body-frame angular velocity
    const Vec3T<S> Omega(W(2, 1), W(0, 2), W(1, 0));
    Mat3T<S> I0;
    Vec3T<S> c0;
    S m;
    body_constants(model, k, I0, c0, m);
    T += Omega.dot(I0 * Omega) / S(2);
  }
  return T;
}

/// Potential energy V(x) = -sum m_k g . E_k c0_k.
template <class S>
S potential_energy(const ModelTpl<S>& model, const Vec3T<S>& x, bool* ok) {
  std::array<Mat3T<S>, 7> E;
  *ok = body_frames(model, x, E);
  if (!*ok) return S(0);
  S V(0);
  for (int k = 0; k < 7; ++k) {
    Mat3T<S> I0;
    Vec3T<S> c0;
    S m;
    body_constants(model, k, I0, c0, m);
    V -= m * model.gravity.dot(E[k] * c0);
  }
  return V;
}

/// The terms of eq. (14) at (x, xdot, xddot) and the torques of eq. (15) with the split.
struct Terms {
  bool ok = false;
  Eigen::Matrix3d M;    ///< d2T / dxdot2
  Eigen::Vector3d c;    ///< d/dt(dT/dxdot) - dT/dx - M xddot = (d2T/dxdot dx) xdot - dT/dx
  Eigen::Vector3d F;    ///< dV/dx
  Eigen::Matrix3d J_x;  ///< dtheta/dx
  double T = 0, V = 0;
  Eigen::Vector3d tau, tau_acc, tau_vel, tau_grav;
};

inline Terms terms(const DesignParams& params, const Eigen::Vector3d& x,
                   const Eigen::Vector3d& xdot, const Eigen::Vector3d& xddot) {
  Terms out;
  // Second derivatives of T in z = (x, xdot) by nested duals.
  using D6 = ad::Dual<double, 6>;
  using H = ad::Dual<D6, 6>;
  const ModelTpl<H> mh(params.cast<H>(), true);
  Vec3T<H> xh, xdh;
  for (int j = 0; j < 6; ++j) {
    H z(D6::variable(j < 3 ? x[j] : xdot[j - 3], j));
    z.d[static_cast<std::size_t>(j)] = D6(1.0);
    (j < 3 ? xh[j] : xdh[j - 3]) = z;
  }
  bool ok = false;
  const H T = kinetic_energy(mh, xh, xdh, &ok);
  if (!ok) return out;
  Eigen::Matrix3d cross;
  Eigen::Vector3d gradT;
  for (int i = 0; i < 3; ++i) {
    gradT[i] = T.v.d[i];
    for (int j = 0; j < 3; ++j) {
      out.M(i, j) = T.d[3 + i].d[3 + j];
      cross(i, j) = T.d[3 + i].d[j];
    }
  }
  out.T = T.v.v;
  out.c = cross * xdot - gradT;
  // dV/dx and dtheta/dx by first-order duals.
  using D3 = ad::Dual<double, 3>;
  const ModelTpl<D3> m3(params.cast<D3>(), true);
  Vec3T<D3> x3;
  for (int j = 0; j < 3; ++j) x3[j] = D3::variable(x[j], j);
  const D3 V = potential_energy(m3, x3, &ok);
  std::array<Mat3T<D3>, 7> E;
  Vec3T<D3> theta;
  body_frames(m3, x3, E, &theta);
  for (int i = 0; i < 3; ++i) {
    out.F[i] = V.d[i];
    for (int j = 0; j < 3; ++j) out.J_x(i, j) = theta[i].d[j];
  }
  out.V = V.v;
  const Eigen::Matrix3d JxT = out.J_x.transpose();
  const Eigen::PartialPivLU<Eigen::Matrix3d> lu(JxT);
  out.tau_acc = lu.solve(out.M * xddot);
  out.tau_vel = lu.solve(out.c);
  out.tau_grav = lu.solve(out.F);
  out.tau = lu.solve(out.M * xddot + out.c + out.F);
  out.ok = true;
  return out;
}

}  // namespace spm::lagrange
