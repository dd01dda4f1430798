// The radical-inverse (Halton) sequence: reproducible quasi-random points, used for workspace
// orientations (docs/CONVENTIONS.md section 7) and for multi-start points.
#pragma once

#include <cstddef>

namespace spm {

/// Element `index` (1-based for the usual sequence) of the radical inverse in `base`, in [0, 1).
inline double halton(std::size_t index, unsigned base) {
  double f = 1, r = 0;
  while (index > 0) {
    f /= base;
    r += f * static_cast<double>(index % base);
    index /= base;
  }
  return r;
}

}  // namespace spm
