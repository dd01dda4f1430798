#include "spm/model.hpp"

#include <Eigen/Eigenvalues>
#include <limits>
#include <optional>

#include "spm/validation.hpp"

namespace spm {

const std::vector<DesignField>& design_fields() {
  constexpr double pi = std::numbers::pi;
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr ValueRange arc{0, pi, true, true, "(0, pi)"};
  constexpr ValueRange positive{0, inf, true, false};
  constexpr ValueRange non_negative{0, inf, false, false};
  // The members in kDesignMembers' order (design_value(p, k) is field k's value).
  constexpr const auto& m = kDesignMembers<double>;
  static const std::vector<DesignField> fields = [&] {
    std::vector<DesignField> f = {
        {"alpha1", m[0], arc, "rad"},
        {"alpha2", m[1], arc, "rad"},
        {"beta", m[2], arc, "rad"},
        {"gamma", m[3], ValueRange{0, pi / 2, true, true, "(0, pi/2)"}, "rad"},
        {"radius", m[4], positive, "m"},
        {"rho1", m[5], positive, "kg/m"},
        {"rho2", m[6], positive, "kg/m"},
        {"rhoP", m[7], positive, "kg/m^3"},
        {"payload_mass", m[8], non_negative, "kg"},
        {"actuator_inertia", nullptr, non_negative, "kg m^2", 3},
    };
    if (f.size() != static_cast<std::size_t>(kDesignFieldCount) ||
        f[kActuatorInertiaField].member != nullptr)
      throw std::logic_error("design_fields() and kDesignMembers disagree");
    return f;
  }();
  return fields;
}

const DesignField* find_design_field(double DesignParams::*member) {
  if (!member) return nullptr;
  for (const DesignField& f : design_fields())
    if (f.member == member) return &f;
  return nullptr;
}

const DesignField* find_design_field(const std::string& name) {
  for (const DesignField& f : design_fields())
    if (name == f.name) return &f;
  return nullptr;
}

namespace {
std::string matrix_text(const Eigen::Matrix3d& M) {
  std::string s = "[";
  for (int r = 0; r < 3; ++r) {
    s += r ? ", [" : "[";
    for (int c = 0; c < 3; ++c) s += (c ? ", " : "") + format_number(M(r, c));
    s += "]";
  }
  return s + "]";
}

/// The payload inertia's issue (section 8), when its entries are finite: not symmetric, a
/// negative principal moment, or principal moments breaking the triangle inequality; each to
/// kRel of its largest entry (the eigensolver's error is ~1e-16 of it).
std::optional<FieldIssue> payload_inertia_issue(const Eigen::Matrix3d& I) {
  constexpr double kRel = 1e-12;
  const double scale = I.cwiseAbs().maxCoeff();
  const double tol = kRel * scale;
  const std::string value = matrix_text(I) + " kg m^2";
  const double asym = (I - I.transpose()).cwiseAbs().maxCoeff();
  if (asym > tol)
    return FieldIssue{"payload_inertia", value +
                                             " is not symmetric: its largest |I[r][c] - "
                                             "I[c][r]| is " +
                                             format_number(asym) +
                                             ", above 1e-12 of its largest "
                                             "entry"};
  const Eigen::Matrix3d sym = (I + I.transpose()) / 2;
  const Eigen::Vector3d l =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(sym, Eigen::EigenvaluesOnly).eigenvalues();
  const std::string moments = "principal moments " + format_number(l[0]) + ", " +
                              format_number(l[1]) + ", " + format_number(l[2]);
  if (l[0] < -tol)
    return FieldIssue{"payload_inertia", value + " is not positive semi-definite: " + moments};
  if (l[0] + l[1] < l[2] - tol)
    return FieldIssue{"payload_inertia", value + " breaks the triangle inequality: " + moments +
                                             " (the two smallest must add up to the largest)"};
  return std::nullopt;
}
}  // namespace

std::vector<FieldIssue> validate(const DesignParams& p) {
  std::vector<FieldIssue> e;
  auto check = [&](const DesignField& f, const std::string& name, double v) {
    if (!f.range.contains(v))
      e.push_back({name, out_of_range_message(format_number(v), f.range, f.unit), f.range});
  };
  for (const DesignField& f : design_fields()) {
    if (f.member) {
      check(f, f.name, p.*f.member);
    } else {  // actuator_inertia, entry by entry
      for (int i = 0; i < 3; ++i)
        check(f, std::string(f.name) + "[" + std::to_string(i) + "]", p.actuator_inertia[i]);
    }
  }
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(p.gravity[k]))
      e.push_back({"gravity[" + std::to_string(k) + "]",
                   format_number(p.gravity[k]) + " m/s^2 must be finite"});
  for (int i = 0; i < 3; ++i) {
    if (p.mode[i] != 1 && p.mode[i] != -1)
      e.push_back({"mode[" + std::to_string(i) + "]",
                   "expected 1 or -1, got " + std::to_string(p.mode[i])});
    if (!std::isfinite(p.theta_reference[i]))
      e.push_back({"theta_reference[" + std::to_string(i) + "]",
                   format_number(p.theta_reference[i]) + " rad must be finite"});
  }
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(p.payload_com[k]))
      e.push_back({"payload_com[" + std::to_string(k) + "]",
                   format_number(p.payload_com[k]) + " m must be finite"});
  bool finite = true;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(p.payload_inertia(r, c))) {
        finite = false;
        e.push_back({"payload_inertia[" + std::to_string(r) + "][" + std::to_string(c) + "]",
                     format_number(p.payload_inertia(r, c)) + " kg m^2 must be finite"});
      }
  if (finite)
    if (auto issue = payload_inertia_issue(p.payload_inertia)) e.push_back(std::move(*issue));
  return e;
}

namespace {
std::string join(const std::vector<std::string>& errors) {
  std::string s = "invalid design: ";
  for (std::size_t k = 0; k < errors.size(); ++k) s += (k ? "; " : "") + errors[k];
  return s;
}
std::vector<std::string> strs(const std::vector<FieldIssue>& issues) {
  std::vector<std::string> s;
  for (const FieldIssue& i : issues) s.push_back(i.str());
  return s;
}
const DesignParams& checked(const DesignParams& p) {
  auto issues = validate(p);
  if (!issues.empty()) throw DesignError(std::move(issues));
  return p;
}
}  // namespace

DesignError::DesignError(std::vector<std::string> errors)
    : std::invalid_argument(join(errors)), errors_(std::move(errors)) {}

DesignError::DesignError(std::vector<FieldIssue> issues)
    : std::invalid_argument(join(strs(issues))),
      issues_(std::move(issues)),
      errors_(strs(issues_)) {}

Model::Model(const DesignParams& p) : ModelTpl<double>(checked(p), true) {
  // Finite inputs can still overflow (a density of 1e300): the derived constants must be finite.
  if (!std::isfinite(platform_mass) || !platform_inertia.allFinite() ||
      !std::isfinite(proximal.mass) || !std::isfinite(distal.mass) || !std::isfinite(proximal.k) ||
      !std::isfinite(distal.k))
    throw DesignError({"radius, rho1, rho2, rhoP = " + format_number(p.radius) + ", " +
                       format_number(p.rho1) + ", " + format_number(p.rho2) + ", " +
                       format_number(p.rhoP) + ": the masses or inertias overflow (not finite)"});
  // The payload moved to O, and the sums with it (a payload of 1e300 kg at 1e10 m).
  if (!std::isfinite(moving_mass) || !payload_inertia_O.allFinite() ||
      !carried_inertia.allFinite() || !carried_com.allFinite() ||
      !std::isfinite(proximal_axial_inertia[0] + proximal_axial_inertia[1] +
                     proximal_axial_inertia[2]))
    throw DesignError(
        {"payload_mass, payload_com, payload_inertia, actuator_inertia = " +
         format_number(p.payload_mass) + ", [" + format_number(p.payload_com[0]) + ", " +
         format_number(p.payload_com[1]) + ", " + format_number(p.payload_com[2]) + "], " +
         matrix_text(p.payload_inertia) + ", [" + format_number(p.actuator_inertia[0]) + ", " +
         format_number(p.actuator_inertia[1]) + ", " + format_number(p.actuator_inertia[2]) +
         "]: the carried masses or inertias overflow (not finite)"});
}

}  // namespace spm
