// Workspace measures over a set of orientations (docs/CONVENTIONS.md section 7): the global
// conditioning index GCI = mean of 1/kappa over orientations sampled uniformly (Haar measure) in a
// tilt-and-torsion region.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <numbers>
#include <string>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/model.hpp"
#include "spm/validation.hpp"

namespace spm {

/// Orientations R = Rz(a) Ry(tilt) Rz(-a) Rz(torsion) (tilt-and-torsion angles about the home
/// pose Rp = I): the platform axis within `tilt_max` of z, torsion in [torsion_lo, torsion_hi].
struct WorkspaceRegion {
  double tilt_max = 0.5;    ///< rad, in [0, pi]
  double torsion_lo = 0.0;  ///< rad
  double torsion_hi = 0.0;  ///< rad, >= torsion_lo
  std::size_t samples = 1000;
  static constexpr std::size_t kMinSamples = 1, kMaxSamples = 10'000'000;
  /// The range of tilt_max, rad.
  static constexpr ValueRange kTiltRange{0, std::numbers::pi, false, false, "[0, pi]"};
  /// Every problem (fields tilt_max, torsion_lo, torsion_hi, samples): tilt_max in kTiltRange,
  /// finite torsions with torsion_hi >= torsion_lo (the issue of torsion_hi carries the range
  /// [torsion_lo, inf)), samples in [kMinSamples, kMaxSamples].
  std::vector<FieldIssue> validate() const;
};

/// `region.samples` orientations, uniform in the Haar measure restricted to the region
/// (cos(tilt) uniform, azimuth uniform, torsion uniform), from the Halton sequence in bases
/// 2, 3, 5 (points 1..N): quasi-random and reproducible.
std::vector<Eigen::Matrix3d> workspace_orientations(const WorkspaceRegion& region);

struct WorkspaceResult {
  double gci = 0;              ///< mean of 1/kappa, unreachable or singular orientations count 0
  double reachable_share = 0;  ///< share of orientations with regular IK in the working modes
  std::size_t samples = 0;
  /// min over the reachable orientations of link_clearance (SPEC.md section 9), deg; 0 when
  /// none is reachable. Singular orientations count (the links are there all the same).
  double link_clearance_deg = 0;
};

/// GCI, reachable share and link clearance of `model` over `orientations` (serial/parallel
/// tolerances from `opts`).
WorkspaceResult workspace_gci(const Model& model, Data& data,
                              const std::vector<Eigen::Matrix3d>& orientations,
                              const EvalOptions& opts);

}  // namespace spm
