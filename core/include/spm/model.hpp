// Design parameters and the immutable, validated model of the spherical 3-RRR
// (docs/CONVENTIONS.md sections 1, 2 and 4; paper eqs. 6-9 for the mass model).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "spm/validation.hpp"

namespace spm {

/// Raw design parameters (SI units, angles in radians). `validate()` lists every problem.
template <class S>
struct DesignParamsTpl {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  S alpha1 = S(std::numbers::pi / 2);         ///< proximal arc angle, (0, pi)
  S alpha2 = S(std::numbers::pi / 2);         ///< distal arc angle, (0, pi)
  S beta = S(std::numbers::pi / 4);           ///< base cone half-angle, (0, pi)
  S gamma = S(std::numbers::pi / 6);          ///< platform cone half-angle, (0, pi/2)
  S radius = S(1);                            ///< sphere radius R, m, > 0
  S rho1 = S(1);                              ///< proximal linear density, kg/m, > 0
  S rho2 = S(1);                              ///< distal linear density, kg/m, > 0
  S rhoP = S(1);                              ///< platform volume density, kg/m^3, > 0
  Vec3 gravity = Vec3(S(0), S(0), S(-9.81));  ///< m/s^2, base frame
  std::array<int, 3> mode{1, 1, 1};           ///< working mode per leg, sign((u x w) . v), +1 or -1
  /// Reference vector of leg i: x_i = cos(xi_i) x_i0 + sin(xi_i) y_i0 (see ModelTpl); default 0.
  std::array<S, 3> theta_reference{S(0), S(0), S(0)};

  template <class T>
  DesignParamsTpl<T> cast() const {
    DesignParamsTpl<T> r;
    r.alpha1 = T(alpha1);
    r.alpha2 = T(alpha2);
    r.beta = T(beta);
    r.gamma = T(gamma);
    r.radius = T(radius);
    r.rho1 = T(rho1);
    r.rho2 = T(rho2);
    r.rhoP = T(rhoP);
    r.gravity = gravity.template cast<T>();
    r.mode = mode;
    for (int i = 0; i < 3; ++i) r.theta_reference[i] = T(theta_reference[i]);
    return r;
  }
};
using DesignParams = DesignParamsTpl<double>;

/// A scalar design parameter: its name (as validate() names the field), member, range and
/// unit (SI).
struct DesignField {
  const char* name;  ///< "alpha1", ..., "rhoP"
  double DesignParams::*member;
  ValueRange range;
  const char* unit;
};
/// alpha1, alpha2, beta, gamma, radius, rho1, rho2, rhoP, in that order.
const std::vector<DesignField>& design_fields();
/// The field of `member`, or nullptr.
const DesignField* find_design_field(double DesignParams::*member);

/// The scalar design parameters of a design of any scalar type S (double, or the dual numbers
/// of the design gradients) in design_fields() order: field k's member is kDesignMembers<S>[k].
/// The one list of that order: design_fields() takes its members from it.
template <class S>
inline constexpr std::array<S DesignParamsTpl<S>::*, 8> kDesignMembers{
    &DesignParamsTpl<S>::alpha1, &DesignParamsTpl<S>::alpha2, &DesignParamsTpl<S>::beta,
    &DesignParamsTpl<S>::gamma,  &DesignParamsTpl<S>::radius, &DesignParamsTpl<S>::rho1,
    &DesignParamsTpl<S>::rho2,   &DesignParamsTpl<S>::rhoP};

/// The member of design field `index` (its position in design_fields(), 0 alpha1 ... 7 rhoP) of
/// a design of any scalar type: e.g. the dual parameter a design gradient seeds. Throws
/// std::out_of_range for an index outside 0..7.
template <class S>
S& design_member(DesignParamsTpl<S>& p, int index) {
  return p.*kDesignMembers<S>.at(static_cast<std::size_t>(index));
}
template <class S>
const S& design_member(const DesignParamsTpl<S>& p, int index) {
  return p.*kDesignMembers<S>.at(static_cast<std::size_t>(index));
}

/// Every problem with `p`, one issue per field: the scalars out of their design_fields() range
/// (the issue carries the range), "gravity[k]" and "theta_reference[i]" not finite, "mode[i]"
/// neither 1 nor -1. Empty when valid.
std::vector<FieldIssue> validate(const DesignParams& p);

/// Thrown by `Model`'s constructor: validate()'s issues (issues(); errors() are their str()),
/// or derived constants that overflow (errors() only, issues() empty).
class DesignError : public std::invalid_argument {
 public:
  explicit DesignError(std::vector<std::string> errors);
  explicit DesignError(std::vector<FieldIssue> issues);
  const std::vector<std::string>& errors() const { return errors_; }
  const std::vector<FieldIssue>& issues() const { return issues_; }

 private:
  std::vector<FieldIssue> issues_;
  std::vector<std::string> errors_;
};

/// Constants of a thin circular arc (docs/CONVENTIONS.md section 4): mass rho R a; centre of mass
/// com_e e + com_n n; inertia about O  k (a I - s_ee e e^T - s_nn n n^T - s_en (e n^T + n e^T)).
template <class S>
struct ArcTpl {
  S a, mass, com_e, com_n, k, s_ee, s_nn, s_en;
  /// Inertia about the axis e itself: k (a - s_ee) (paper eq. 6 with R = 1).
  S inertia_ee() const { return k * (a - s_ee); }

  static ArcTpl make(const S& rho, const S& R, const S& a) {
    using std::cos;
    using std::sin;
    ArcTpl c;
    c.a = a;
    c.mass = rho * R * a;
    c.com_e = R / a * sin(a);
    c.com_n = R / a * (S(1) - cos(a));
    c.k = rho * R * R * R;
    c.s_ee = a / S(2) + sin(S(2) * a) / S(4);
    c.s_nn = a / S(2) - sin(S(2) * a) / S(4);
    c.s_en = sin(a) * sin(a) / S(2);
    return c;
  }
  /// I x for the arc from e towards n, without forming I.
  template <class V>
  V inertia_times(const V& e, const V& n, const V& x) const {
    const S ex = e.dot(x), nx = n.dot(x);
    return k * (a * x - (s_ee * ex + s_en * nx) * e - (s_nn * nx + s_en * ex) * n);
  }
  template <class V>
  Eigen::Matrix<S, 3, 3> inertia(const V& e, const V& n) const {
    using M3 = Eigen::Matrix<S, 3, 3>;
    return k * (a * M3::Identity() - s_ee * e * e.transpose() - s_nn * n * n.transpose() -
                s_en * (e * n.transpose() + n * e.transpose()));
  }
  template <class V>
  V com(const V& e, const V& n) const {
    return com_e * e + com_n * n;
  }
};

/// The immutable model: parameters plus the derived constants (axes, arcs, platform).
/// Frames (docs/CONVENTIONS.md section 2): eta_i = 2 pi (i-1)/3,
///   u_i  = (sin b cos eta_i, sin b sin eta_i, -cos b),
///   x_i0 = (cos b cos eta_i, cos b sin eta_i, sin b)  (normal to u_i, in the plane of u_i and z),
///   y_i0 = u_i x x_i0 = (sin eta_i, -cos eta_i, 0),
///   x_i  = cos(xi_i) x_i0 + sin(xi_i) y_i0,  y_i = u_i x x_i,
///   v_i0 = (sin g cos eta_i, sin g sin eta_i, cos g).
template <class S>
class ModelTpl {
 public:
  using Scalar = S;
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  using Mat3 = Eigen::Matrix<S, 3, 3>;

  /// Builds the derived constants without validating: use `Model` (double), which validates.
  explicit ModelTpl(const DesignParamsTpl<S>& p, bool validated_elsewhere) : params_(p) {
    (void)validated_elsewhere;
    using std::cos;
    using std::sin;
    using std::sqrt;
    c_a1 = cos(p.alpha1);
    s_a1 = sin(p.alpha1);
    c_a2 = cos(p.alpha2);
    s_a2 = sin(p.alpha2);
    for (int i = 0; i < 3; ++i) {
      const double eta = 2.0 * std::numbers::pi * i / 3.0;
      const S ce = S(std::cos(eta)), se = S(std::sin(eta));
      u[i] = Vec3(sin(p.beta) * ce, sin(p.beta) * se, -cos(p.beta));
      const Vec3 x0(cos(p.beta) * ce, cos(p.beta) * se, sin(p.beta));
      const Vec3 y0(se, -ce, S(0));
      x[i] = cos(p.theta_reference[i]) * x0 + sin(p.theta_reference[i]) * y0;
      y[i] = u[i].cross(x[i]);
      v0[i] = Vec3(sin(p.gamma) * ce, sin(p.gamma) * se, cos(p.gamma));
      mode[i] = p.mode[i];
    }
    gravity = p.gravity;
    proximal = ArcTpl<S>::make(p.rho1, p.radius, p.alpha1);
    distal = ArcTpl<S>::make(p.rho2, p.radius, p.alpha2);
    const S R = p.radius, sg = sin(p.gamma), cg = cos(p.gamma);
    const S R3 = R * R * R, R5 = R3 * R * R;
    const S sqrt3 = sqrt(S(3));
    platform_mass = p.rhoP * R3 * sqrt3 / S(4) * sg * sg * cg;
    platform_com = Vec3(S(0), S(0), S(3) / S(4) * R * cg);
    const S i33 = S(3) * sqrt3 * p.rhoP * R5 * sg * sg * sg * sg * cg / S(80);
    const S i11 = S(3) * sqrt3 * p.rhoP * R5 * sg * sg * cg * (sg * sg + S(8) * cg * cg) / S(160);
    platform_inertia = Vec3(i11, i11, i33);
    moving_mass = S(3) * (proximal.mass + distal.mass) + platform_mass;
  }

  const DesignParamsTpl<S>& params() const { return params_; }

  S c_a1, s_a1, c_a2, s_a2;     ///< cos/sin of alpha1, alpha2
  std::array<Vec3, 3> u, x, y;  ///< base axes and reference frame of each actuated joint
  std::array<Vec3, 3> v0;       ///< platform axes in the platform frame
  std::array<int, 3> mode;      ///< working modes
  Vec3 gravity;                 ///< m/s^2, base frame
  ArcTpl<S> proximal, distal;   ///< link constants (one link of each kind)
  S platform_mass;              ///< kg
  Vec3 platform_com;            ///< platform frame, m
  Vec3 platform_inertia;        ///< principal inertia about O, platform frame, kg m^2
  S moving_mass;                ///< links and platform, kg

 private:
  DesignParamsTpl<S> params_;
};

/// The validated double-precision model. Throws DesignError listing every bad parameter.
class Model : public ModelTpl<double> {
 public:
  explicit Model(const DesignParams& p);
};

}  // namespace spm
