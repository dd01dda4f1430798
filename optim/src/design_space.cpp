#include "spm/optim/design_space.hpp"

#include <limits>
#include <numbers>
#include <stdexcept>

namespace spm::optim {

const std::vector<DesignKey>& design_keys() {
  constexpr double deg = std::numbers::pi / 180.0;
  constexpr double inf = std::numeric_limits<double>::infinity();
  static const std::vector<DesignKey> keys = {
      {"alpha1_deg", 0, 180, true, "deg", deg, &DesignParams::alpha1, 0},
      {"alpha2_deg", 0, 180, true, "deg", deg, &DesignParams::alpha2, 1},
      {"beta_deg", 0, 180, true, "deg", deg, &DesignParams::beta, 2},
      {"gamma_deg", 0, 90, true, "deg", deg, &DesignParams::gamma, 3},
      {"radius_m", 0, inf, false, "m", 1.0, &DesignParams::radius, 4},
      {"proximal_density_kg_per_m", 0, inf, false, "kg/m", 1.0, &DesignParams::rho1, 5},
      {"distal_density_kg_per_m", 0, inf, false, "kg/m", 1.0, &DesignParams::rho2, 6},
      {"platform_density_kg_per_m3", 0, inf, false, "kg/m^3", 1.0, &DesignParams::rhoP, 7},
  };
  return keys;
}

const DesignKey* find_design_key(const std::string& key) {
  for (const auto& k : design_keys())
    if (key == k.key) return &k;
  return nullptr;
}

const std::vector<std::string>& numeric_design_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k;
    for (const auto& d : design_keys()) k.push_back(d.key);
    return k;
  }();
  return keys;
}

double get_design_key(const DesignParams& p, const std::string& key) {
  const DesignKey* k = find_design_key(key);
  if (!k) throw std::invalid_argument("unknown design key " + key);
  return p.*k->member / k->scale;
}

void set_design_key(DesignParams& p, const std::string& key, double value) {
  const DesignKey* k = find_design_key(key);
  if (!k) throw std::invalid_argument("unknown design key " + key);
  p.*k->member = value * k->scale;
}

}  // namespace spm::optim
