// ZXZ Euler angles x = (psi, phi, delta): Rp = Rz(psi) Rx(phi) Rz(delta) and the rate map
// omega = G_T(psi, phi) xdot (docs/CONVENTIONS.md section 2, paper eq. 1).
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace spm {

template <class S>
Eigen::Matrix<S, 3, 3> rotation_zxz(const S& psi, const S& phi, const S& delta) {
  using std::cos;
  using std::sin;
  const S c1 = cos(psi), s1 = sin(psi), c2 = cos(phi), s2 = sin(phi), c3 = cos(delta),
          s3 = sin(delta);
  Eigen::Matrix<S, 3, 3> R;
  R << c1 * c3 - s1 * c2 * s3, -c1 * s3 - s1 * c2 * c3, s1 * s2,  //
      s1 * c3 + c1 * c2 * s3, -s1 * s3 + c1 * c2 * c3, -c1 * s2,  //
      s2 * s3, s2 * c3, c2;
  return R;
}

/// G_T of paper eq. (1): columns are the base-frame axes of psi, phi and delta.
template <class S>
Eigen::Matrix<S, 3, 3> G_T(const S& psi, const S& phi) {
  using std::cos;
  using std::sin;
  Eigen::Matrix<S, 3, 3> G;
  G << S(0), cos(psi), sin(psi) * sin(phi),  //
      S(0), sin(psi), -cos(psi) * sin(phi),  //
      S(1), S(0), cos(phi);
  return G;
}

/// d/dt G_T along (psidot, phidot).
template <class S>
Eigen::Matrix<S, 3, 3> G_T_dot(const S& psi, const S& phi, const S& psidot, const S& phidot) {
  using std::cos;
  using std::sin;
  const S cp = cos(psi), sp = sin(psi), cf = cos(phi), sf = sin(phi);
  Eigen::Matrix<S, 3, 3> Gd;
  Gd << S(0), -sp * psidot, cp * sf * psidot + sp * cf * phidot,  //
      S(0), cp * psidot, sp * sf * psidot - cp * cf * phidot,     //
      S(0), S(0), -sf * phidot;
  return Gd;
}

}  // namespace spm
