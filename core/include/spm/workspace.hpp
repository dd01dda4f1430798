// Workspace measures over a set of orientations (SPEC.md section 7): the global conditioning
// index GCI = mean of 1/kappa over orientations sampled uniformly (Haar measure) in a
// tilt-and-torsion region.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/model.hpp"

namespace spm {

/// Orientations R = Rz(a) Ry(tilt) Rz(-a) Rz(torsion) (tilt-and-torsion angles about the home
/// pose Rp = I): the platform axis within `tilt_max` of z, torsion in [torsion_lo, torsion_hi].
struct WorkspaceRegion {
  double tilt_max = 0.5;    ///< rad, in [0, pi]
  double torsion_lo = 0.0;  ///< rad
  double torsion_hi = 0.0;  ///< rad, >= torsion_lo
  std::size_t samples = 1000;
  std::vector<std::string> validate() const;
};

/// `region.samples` orientations, uniform in the Haar measure restricted to the region
/// (cos(tilt) uniform, azimuth uniform, torsion uniform), from the Halton sequence in bases
/// 2, 3, 5 (points 1..N): quasi-random and reproducible.
std::vector<Eigen::Matrix3d> workspace_orientations(const WorkspaceRegion& region);

struct WorkspaceResult {
  double gci = 0;              ///< mean of 1/kappa, unreachable or singular orientations count 0
  double reachable_share = 0;  ///< share of orientations with regular IK in the working modes
  std::size_t samples = 0;
};

/// GCI of `model` over `orientations` (serial/parallel tolerances from `opts`).
WorkspaceResult workspace_gci(const Model& model, Data& data,
                              const std::vector<Eigen::Matrix3d>& orientations,
                              const EvalOptions& opts);

}  // namespace spm
