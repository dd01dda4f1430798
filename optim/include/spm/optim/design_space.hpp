// The numeric design keys (config names with units) that sweeps and optimizers vary, their
// ranges and their map onto DesignParams (docs/CONVENTIONS.md section 1).
#pragma once

#include <string>
#include <vector>

#include "spm/model.hpp"

namespace spm::optim {

struct DesignKey {
  const char* key;   ///< e.g. "alpha1_deg"
  double lo, hi;     ///< range in config units; lo always open
  bool open_hi;      ///< hi open (angles) or closed (+inf for sizes and densities)
  const char* unit;  ///< "deg", "m", "kg/m", "kg/m^3"
  double scale;      ///< config unit -> SI
  double DesignParams::*member;
  int index;  ///< 0..7, the AD direction of this key
};

const std::vector<DesignKey>& design_keys();
const DesignKey* find_design_key(const std::string& key);
const std::vector<std::string>& numeric_design_keys();

/// Value of a numeric design key in config units; sets it (no validation). Throw
/// std::invalid_argument for an unknown key.
double get_design_key(const DesignParams& p, const std::string& key);
void set_design_key(DesignParams& p, const std::string& key, double value);

}  // namespace spm::optim
