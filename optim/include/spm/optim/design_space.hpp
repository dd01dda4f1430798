// The numeric design keys (config names with units) that sweeps and optimizers vary, their
// ranges and their map onto DesignParams (docs/CONVENTIONS.md sections 1 and 8).
#pragma once

#include <string>
#include <vector>

#include "spm/model.hpp"

namespace spm::optim {

/// One numeric design key: a core design field (design_fields()[index]) in config units. A key
/// of an array field sets every entry to its value (actuator_inertia_kg_m2: the three joints'
/// identical motors) and reads entry 0.
struct DesignKey {
  const char* key;        ///< e.g. "alpha1_deg"
  double lo, hi;          ///< range in config units
  bool open_lo, open_hi;  ///< lo open (angles, sizes, densities) or closed (0 kg of payload)
                          ///< and hi open (angles) or closed (+inf)
  const char* unit;       ///< "deg", "m", "kg/m", "kg/m^3", "kg", "kg m^2"
  double scale;           ///< config unit -> SI
  /// The key's core design field: its position in design_fields(), read and set through
  /// design_value / set_design_value (get_design_key, set_design_key, the gradients' seeds).
  int index;
  /// The range as a ValueRange (in config units).
  ValueRange range() const { return {lo, hi, open_lo, open_hi, nullptr}; }
};

/// One key per core design field, in design_fields() order (key k has index k).
const std::vector<DesignKey>& design_keys();
const DesignKey* find_design_key(const std::string& key);
const std::vector<std::string>& numeric_design_keys();

/// Value of a numeric design key in config units; sets it (no validation). Throw
/// std::invalid_argument for an unknown key.
double get_design_key(const DesignParams& p, const std::string& key);
void set_design_key(DesignParams& p, const std::string& key, double value);

}  // namespace spm::optim
