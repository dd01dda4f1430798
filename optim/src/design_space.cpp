#include "spm/optim/design_space.hpp"

#include <iterator>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace spm::optim {

const std::vector<DesignKey>& design_keys() {
  constexpr double deg = std::numbers::pi / 180.0;
  // The config's names and units of core's design fields, in design_fields() order; the ranges
  // are core's (design_fields), in config units.
  struct Name {
    const char* key;
    const char* unit;
    double scale;
    const char* field;
  };
  static const Name names[] = {
      {"alpha1_deg", "deg", deg, "alpha1"},
      {"alpha2_deg", "deg", deg, "alpha2"},
      {"beta_deg", "deg", deg, "beta"},
      {"gamma_deg", "deg", deg, "gamma"},
      {"radius_m", "m", 1.0, "radius"},
      {"proximal_density_kg_per_m", "kg/m", 1.0, "rho1"},
      {"distal_density_kg_per_m", "kg/m", 1.0, "rho2"},
      {"platform_density_kg_per_m3", "kg/m^3", 1.0, "rhoP"},
      {"payload_mass_kg", "kg", 1.0, "payload_mass"},
      {"actuator_inertia_kg_m2", "kg m^2", 1.0, "actuator_inertia"},
  };
  static const std::vector<DesignKey> keys = [] {
    std::vector<DesignKey> k;
    const auto& fields = design_fields();
    if (std::size(names) != fields.size()) throw std::logic_error("a design field without its key");
    for (const Name& n : names) {
      const auto index = static_cast<int>(k.size());
      const DesignField* f = find_design_field(n.field);
      if (!f || f != &fields[static_cast<std::size_t>(index)])
        throw std::logic_error(std::string("design key ") + n.key + " without its core field");
      const ValueRange r = f->range.in_unit(n.scale);
      k.push_back({n.key, r.lo, r.hi, r.open_lo, r.open_hi, n.unit, n.scale, index});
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
  return design_value(p, k->index) / k->scale;
}

void set_design_key(DesignParams& p, const std::string& key, double value) {
  const DesignKey* k = find_design_key(key);
  if (!k) throw std::invalid_argument("unknown design key " + key);
  set_design_value(p, k->index, value * k->scale);
}

}  // namespace spm::optim
