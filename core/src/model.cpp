#include "spm/model.hpp"

#include "spm/validation.hpp"

namespace spm {

const std::vector<DesignField>& design_fields() {
  constexpr double pi = std::numbers::pi;
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr ValueRange arc{0, pi, true, true, "(0, pi)"};
  constexpr ValueRange positive{0, inf, true, false};
  // The members in kDesignMembers' order (design_member(p, k) is field k's member).
  constexpr const auto& m = kDesignMembers<double>;
  static const std::vector<DesignField> fields = {
      {"alpha1", m[0], arc, "rad"},
      {"alpha2", m[1], arc, "rad"},
      {"beta", m[2], arc, "rad"},
      {"gamma", m[3], ValueRange{0, pi / 2, true, true, "(0, pi/2)"}, "rad"},
      {"radius", m[4], positive, "m"},
      {"rho1", m[5], positive, "kg/m"},
      {"rho2", m[6], positive, "kg/m"},
      {"rhoP", m[7], positive, "kg/m^3"},
  };
  return fields;
}

const DesignField* find_design_field(double DesignParams::*member) {
  for (const DesignField& f : design_fields())
    if (f.member == member) return &f;
  return nullptr;
}

std::vector<FieldIssue> validate(const DesignParams& p) {
  std::vector<FieldIssue> e;
  for (const DesignField& f : design_fields())
    if (const double v = p.*f.member; !f.range.contains(v))
      e.push_back({f.name, out_of_range_message(format_number(v), f.range, f.unit), f.range});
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
  if (!std::isfinite(moving_mass) || !platform_inertia.allFinite() || !std::isfinite(proximal.k) ||
      !std::isfinite(distal.k))
    throw DesignError({"radius, rho1, rho2, rhoP = " + format_number(p.radius) + ", " +
                       format_number(p.rho1) + ", " + format_number(p.rho2) + ", " +
                       format_number(p.rhoP) + ": the masses or inertias overflow (not finite)"});
}

}  // namespace spm
