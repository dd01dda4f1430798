#include "spm/model.hpp"
#include "spm/validation.hpp"


namespace spm {
namespace {

void open_range(std::vector<std::string>& errors, const char* name, double v, double lo, double hi,
                const char* range) {
  if (!(v > lo && v < hi))
    errors.push_back(std::string(name) + " = " + format_number(v) +
                     " rad is outside its open range " + range);
}

void positive(std::vector<std::string>& errors, const char* name, double v, const char* unit) {
  if (!(v > 0.0 && std::isfinite(v)))
    errors.push_back(std::string(name) + " = " + format_number(v) + " " + unit +
                     " must be positive and finite");
}

}  // namespace

std::vector<std::string> validate(const DesignParams& p) {
  constexpr double pi = std::numbers::pi;
  std::vector<std::string> errors;
  open_range(errors, "alpha1", p.alpha1, 0.0, pi, "(0, pi)");
  open_range(errors, "alpha2", p.alpha2, 0.0, pi, "(0, pi)");
  open_range(errors, "beta", p.beta, 0.0, pi, "(0, pi)");
  open_range(errors, "gamma", p.gamma, 0.0, pi / 2, "(0, pi/2)");
  positive(errors, "radius", p.radius, "m");
  positive(errors, "rho1", p.rho1, "kg/m");
  positive(errors, "rho2", p.rho2, "kg/m");
  positive(errors, "rhoP", p.rhoP, "kg/m^3");
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(p.gravity[k]))
      errors.push_back("gravity[" + std::to_string(k) + "] = " + format_number(p.gravity[k]) +
                       " m/s^2 must be finite");
  for (int i = 0; i < 3; ++i) {
    if (p.mode[i] != 1 && p.mode[i] != -1)
      errors.push_back("mode[" + std::to_string(i) + "] = " + std::to_string(p.mode[i]) +
                       " must be +1 or -1");
    if (!std::isfinite(p.theta_reference[i]))
      errors.push_back("theta_reference[" + std::to_string(i) +
                       "] = " + format_number(p.theta_reference[i]) + " rad must be finite");
  }
  return errors;
}

namespace {
std::string join(const std::vector<std::string>& errors) {
  std::string s = "invalid design: ";
  for (std::size_t k = 0; k < errors.size(); ++k) s += (k ? "; " : "") + errors[k];
  return s;
}
const DesignParams& checked(const DesignParams& p) {
  auto errors = validate(p);
  if (!errors.empty()) throw DesignError(std::move(errors));
  return p;
}
}  // namespace

DesignError::DesignError(std::vector<std::string> errors)
    : std::invalid_argument(join(errors)), errors_(std::move(errors)) {}

Model::Model(const DesignParams& p) : ModelTpl<double>(checked(p), true) {
  // Finite inputs can still overflow (a density of 1e300): the derived constants must be finite.
  if (!std::isfinite(moving_mass) || !platform_inertia.allFinite() || !std::isfinite(proximal.k) ||
      !std::isfinite(distal.k))
    throw DesignError({"radius, rho1, rho2, rhoP = " + format_number(p.radius) + ", " +
                       format_number(p.rho1) + ", " + format_number(p.rho2) + ", " +
                       format_number(p.rhoP) + ": the masses or inertias overflow (not finite)"});
}

}  // namespace spm
