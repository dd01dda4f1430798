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
#include <type_traits>
#include <vector>

#include "spm/validation.hpp"

namespace spm {

/// Which pairs of links can touch (docs/CONVENTIONS.md section 9). Single: every link on one
/// sphere, every pair of links of two different legs. Nested: proximal links on one sphere,
/// distal links on a larger one; only proximal-proximal and distal-distal pairs.
enum class LinkLayers { Single, Nested };
inline const char* to_string(LinkLayers l) { return l == LinkLayers::Single ? "single" : "nested"; }

/// Raw design parameters (SI units, angles in radians). `validate()` lists every problem.
template <class S>
struct DesignParamsTpl {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  using Mat3 = Eigen::Matrix<S, 3, 3>;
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
  /// Payload fixed to the platform (docs/CONVENTIONS.md section 8): mass m_L, kg, >= 0; centre
  /// of mass c_L, m, platform frame; inertia I_L about c_L, kg m^2, platform frame (symmetric,
  /// positive semi-definite, principal moments obeying the triangle inequality). Default: none.
  S payload_mass = S(0);
  Vec3 payload_com = Vec3::Zero();
  Mat3 payload_inertia = Mat3::Zero();
  /// Rotor and gear inertia reflected to actuated joint i, kg m^2, >= 0 (section 8).
  std::array<S, 3> actuator_inertia{S(0), S(0), S(0)};
  /// How the links are stacked (section 9): which pairs link_clearance_deg checks.
  LinkLayers link_layers = LinkLayers::Single;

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
    r.payload_mass = T(payload_mass);
    r.payload_com = payload_com.template cast<T>();
    r.payload_inertia = payload_inertia.template cast<T>();
    for (int i = 0; i < 3; ++i) r.actuator_inertia[i] = T(actuator_inertia[i]);
    r.link_layers = link_layers;
    return r;
  }
};
using DesignParams = DesignParamsTpl<double>;

/// A design parameter (docs/CONVENTIONS.md sections 1 and 8): a scalar member, or an array
/// member whose entries a design sets together (actuator_inertia: identical motors). Its name
/// (as validate() names the field; an array's entries are "name[i]"), the range of each entry
/// and its unit (SI).
struct DesignField {
  const char* name;  ///< "alpha1", ..., "rhoP", "payload_mass", "actuator_inertia"
  /// The scalar member; nullptr for an array field (read and set those by index:
  /// design_value, set_design_value).
  double DesignParams::*member;
  ValueRange range;
  const char* unit;
  int entries = 1;  ///< 1 for a scalar; 3 for actuator_inertia (one per joint)
};
/// alpha1, alpha2, beta, gamma, radius, rho1, rho2, rhoP, payload_mass, actuator_inertia, in that
/// order: field k's index is k (kDesignFieldCount in all).
const std::vector<DesignField>& design_fields();
/// The field of the scalar `member`, or nullptr (also for nullptr).
const DesignField* find_design_field(double DesignParams::*member);
/// The field named `name` ("actuator_inertia", not "actuator_inertia[0]"), or nullptr.
const DesignField* find_design_field(const std::string& name);

/// The number of design fields, and the index of the one array field.
inline constexpr int kDesignFieldCount = 10;
inline constexpr int kActuatorInertiaField = 9;

/// The scalar design parameters of a design of any scalar type S (double, or the dual numbers
/// of the design gradients) in design_fields() order: field k < kActuatorInertiaField is member
/// kDesignMembers<S>[k]; field kActuatorInertiaField is the array actuator_inertia. The one list
/// of that order: design_fields() takes its members from it.
template <class S>
inline constexpr std::array<S DesignParamsTpl<S>::*, kActuatorInertiaField> kDesignMembers{
    &DesignParamsTpl<S>::alpha1, &DesignParamsTpl<S>::alpha2, &DesignParamsTpl<S>::beta,
    &DesignParamsTpl<S>::gamma,  &DesignParamsTpl<S>::radius, &DesignParamsTpl<S>::rho1,
    &DesignParamsTpl<S>::rho2,   &DesignParamsTpl<S>::rhoP,   &DesignParamsTpl<S>::payload_mass};

namespace detail {
[[noreturn]] inline void bad_design_index(int index) {
  throw std::out_of_range("design field index " + std::to_string(index) + " is not in 0.." +
                          std::to_string(kDesignFieldCount - 1));
}
}  // namespace detail

/// The value of design field `index` (its position in design_fields(): 0 alpha1 ... 7 rhoP,
/// 8 payload_mass, 9 actuator_inertia) of a design of any scalar type. actuator_inertia reads
/// joint 0's entry (a design sets all three together). Throws std::out_of_range for an index
/// outside 0..kDesignFieldCount-1. With set_design_value, the one map from a field index to the
/// parameters: design keys and the dual seeds of design gradients go through it.
template <class S>
S design_value(const DesignParamsTpl<S>& p, int index) {
  if (index >= 0 && index < kActuatorInertiaField)
    return p.*kDesignMembers<S>[static_cast<std::size_t>(index)];
  if (index == kActuatorInertiaField) return p.actuator_inertia[0];
  detail::bad_design_index(index);
}
/// Sets design field `index` to `value`: a scalar member, or every entry of an array field (the
/// three actuator inertias, each the same value, e.g. the same dual seed). Throws
/// std::out_of_range as design_value.
template <class S>
void set_design_value(DesignParamsTpl<S>& p, int index, const std::type_identity_t<S>& value) {
  if (index >= 0 && index < kActuatorInertiaField) {
    p.*kDesignMembers<S>[static_cast<std::size_t>(index)] = value;
  } else if (index == kActuatorInertiaField) {
    for (S& a : p.actuator_inertia) a = value;
  } else {
    detail::bad_design_index(index);
  }
}

/// Every problem with `p`, one issue per field: the design fields out of their design_fields()
/// range (the issue carries the range; "actuator_inertia[i]" per entry), "gravity[k]" and
/// "theta_reference[i]" not finite, "mode[i]" neither 1 nor -1, "payload_com[k]" and
/// "payload_inertia[r][c]" not finite, and "payload_inertia" (when finite) not symmetric (to
/// 1e-12 of its largest entry), with a negative principal moment or with principal moments
/// that break the triangle inequality I_a + I_b >= I_c (both to 1e-12 of its largest
/// entry). Empty when valid.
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
    // What the platform carries (section 8): the payload's inertia moved to O (parallel axes,
    // symmetrized: validate() allows an asymmetry of 1e-12), added to the platform's. With no
    // payload every added term is an exact zero, so carried_inertia is diag(platform_inertia)
    // to the bit.
    payload_mass = p.payload_mass;
    payload_com = p.payload_com;
    const Vec3& cL = p.payload_com;
    payload_inertia_O =
        (p.payload_inertia + p.payload_inertia.transpose()) / S(2) +
        p.payload_mass * (cL.squaredNorm() * Mat3::Identity() - cL * cL.transpose());
    carried_inertia = Mat3(platform_inertia.asDiagonal()) + payload_inertia_O;
    carried_mass = platform_mass + payload_mass;
    // c_P + m_L / (m_P + m_L) (c_L - c_P): c_P to the bit without payload.
    carried_com = platform_com + payload_mass / carried_mass * (payload_com - platform_com);
    for (int i = 0; i < 3; ++i) {
      actuator_inertia[i] = p.actuator_inertia[i];
      proximal_axial_inertia[i] = proximal.inertia_ee() + actuator_inertia[i];
    }
    moving_mass = S(3) * (proximal.mass + distal.mass) + platform_mass + payload_mass;
  }

  const DesignParamsTpl<S>& params() const { return params_; }

  S c_a1, s_a1, c_a2, s_a2;     ///< cos/sin of alpha1, alpha2
  std::array<Vec3, 3> u, x, y;  ///< base axes and reference frame of each actuated joint
  std::array<Vec3, 3> v0;       ///< platform axes in the platform frame
  std::array<int, 3> mode;      ///< working modes
  Vec3 gravity;                 ///< m/s^2, base frame
  ArcTpl<S> proximal, distal;   ///< link constants (one link of each kind)
  S platform_mass;              ///< the platform alone (the pyramid), kg
  Vec3 platform_com;            ///< the platform alone, platform frame, m
  Vec3 platform_inertia;        ///< the platform alone: principal inertia about O, platform frame
  /// The payload (section 8): mass, kg; centre of mass, platform frame, m; inertia about O,
  /// platform frame, kg m^2: I_L + m_L (|c_L|^2 I - c_L c_L^T).
  S payload_mass;
  Vec3 payload_com;
  Mat3 payload_inertia_O;
  /// The carried body, platform and payload together: mass, kg; centre of mass, platform frame,
  /// m; inertia about O, platform frame, kg m^2: diag(platform_inertia) + payload_inertia_O
  /// (diag(platform_inertia) exactly without payload). dynamics.hpp uses carried_inertia; it
  /// weighs the two bodies term by term (m_P at c_P, m_L at c_L), so that no payload adds exact
  /// zeros; carried_mass and carried_com are for reports (and c_P, m_P to the bit without one).
  S carried_mass;
  Vec3 carried_com;
  Mat3 carried_inertia;
  /// Rotor and gear inertia reflected to actuated joint i, kg m^2 (section 8), and the inertia
  /// about u_i that joint i drives directly: proximal.inertia_ee() + actuator_inertia[i].
  std::array<S, 3> actuator_inertia, proximal_axial_inertia;
  S moving_mass;  ///< links, platform and payload, kg

 private:
  DesignParamsTpl<S> params_;
};

/// The validated double-precision model. Throws DesignError listing every bad parameter.
class Model : public ModelTpl<double> {
 public:
  explicit Model(const DesignParams& p);
};

}  // namespace spm
