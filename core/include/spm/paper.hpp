// The seed paper's example (docs/CONVENTIONS.md section 6): its design and time grid; its
// trajectory is HarmonicTrajectory::paper() (trajectory.hpp).
#pragma once

#include "spm/model.hpp"
#include "spm/trajectory.hpp"

namespace spm {

/// alpha1 = alpha2 = 90 deg, beta = 45 deg, gamma = 30 deg, R = 1 m; densities are not in the
/// paper: 1 kg/m for both links and 1 kg/m^3 for the platform (assumed, stated in every report).
DesignParams paper_design();
/// t in [0, 6.5] s, dt = 0.01 s: 651 samples.
TimeGrid paper_time_grid();

}  // namespace spm
