#include "spm/optim/design_space.hpp"

#include <limits>
#include <numbers>
#include <stdexcept>

namespace spm::optim {

const std::vector<DesignKey>& design_keys() {
  constexpr double deg = std::numbers::pi / 180.0;
  // The config's names and units of core's design fields; the ranges are core's (design_fields),
  // in config units.
  struct Name {
    const char* key;
    const char* unit;
    double scale;
    double DesignParams::*member;
  };
  static const Name names[] = {
      {"alpha1_deg", "deg", deg, &DesignParams::alpha1},
      {"alpha2_deg", "deg", deg, &DesignParams::alpha2},
      {"beta_deg", "deg", deg, &DesignParams::beta},
      {"gamma_deg", "deg", deg, &DesignParams::gamma},
      {"radius_m", "m", 1.0, &DesignParams::radius},
      {"proximal_density_kg_per_m", "kg/m", 1.0, &DesignParams::rho1},
      {"distal_density_kg_per_m", "kg/m", 1.0, &DesignParams::rho2},
      {"platform_density_kg_per_m3", "kg/m^3", 1.0, &DesignParams::rhoP},
  };
  static const std::vector<DesignKey> keys = [] {
    std::vector<DesignKey> k;
    int index = 0;
    for (const Name& n : names) {
      const DesignField* f = find_design_field(n.member);
      if (!f || !f->range.open_lo) throw std::logic_error("design key without its core field");
      const ValueRange r = f->range.in_unit(n.scale);
      k.push_back({n.key, r.lo, r.hi, r.open_hi, n.unit, n.scale, n.member, index++});
    }
    return k;
  }();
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
