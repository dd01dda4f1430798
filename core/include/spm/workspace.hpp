// Workspace measures over a set of orientations (docs/CONVENTIONS.md section 7): the global
// conditioning index GCI = mean of 1/kappa over orientations sampled uniformly (Haar measure) in a
// tilt-and-torsion region.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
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
/// Orientations [first, last) of those (last clamped to region.samples): the same matrices,
/// made without the others.
std::vector<Eigen::Matrix3d> workspace_orientations(const WorkspaceRegion& region,
                                                    std::size_t first, std::size_t last);

struct WorkspaceResult {
  double gci = 0;              ///< mean of 1/kappa, unreachable or singular orientations count 0
  double reachable_share = 0;  ///< share of orientations with regular IK in the working modes
  std::size_t samples = 0;
  /// min over the reachable orientations of link_clearance (SPEC.md section 9), deg; 0 when
  /// none is reachable. Singular orientations count (the links are there all the same).
  double link_clearance_deg = 0;
};

/// workspace_visit_order permutes the orientations' indices within consecutive chunks of this
/// many (workspace_gci sums 1/kappa a chunk at a time, in the orientations' order).
inline constexpr std::size_t kWorkspaceOrderChunk = 4096;

/// An order to visit `orientations` in (a permutation of each chunk of kWorkspaceOrderChunk
/// indices) where consecutive ones are near each other: sorted by a Morton code of the platform
/// axis's x, y and the twist about z. It depends on the orientations alone: compute it once for
/// many designs and give it to workspace_gci, whose clearance screen then excludes more.
std::vector<std::uint32_t> workspace_visit_order(const std::vector<Eigen::Matrix3d>& orientations);

/// GCI, reachable share and link clearance of `model` over `orientations` (serial/parallel
/// tolerances from `opts`). With opts.simd resolving to Scalar, the reference path: each
/// orientation with the scalar functions, every clearance computed. Otherwise the vectorized
/// kernel (spm/simd.hpp) evaluates the orientations a block at a time (the scalar path takes
/// the lanes it does not settle), and an orientation's link clearance is computed (from the
/// scalar axes) only where it could be below the least so far (the argument of the trajectory's
/// screen, docs/CONVENTIONS.md section 9); 1/kappa is summed in the orientations' order. Both
/// give the same reachable share and link clearance, and a GCI equal to rounding (the kernel's
/// kappa). `order`: empty (the orientations' order), or workspace_visit_order's, which gives
/// the same results faster; anything else that is not a permutation within chunks throws
/// std::invalid_argument.
WorkspaceResult workspace_gci(const Model& model, Data& data,
                              const std::vector<Eigen::Matrix3d>& orientations,
                              const EvalOptions& opts, std::span<const std::uint32_t> order = {});

/// One part of workspace_gci's work, to spread it over threads or processes: orientations
/// [first, last), their 1/kappa each (0 where unreachable or singular) in the orientations'
/// order, how many are reachable and their least link clearance (deg; inf when none is).
struct WorkspacePart {
  std::size_t first = 0;
  std::vector<double> inv_kappa;
  std::size_t reachable = 0;
  double link_clearance_deg = std::numeric_limits<double>::infinity();
};

/// The part [first, last) of workspace_gci(model, data, orientations, opts, order): `first` a
/// multiple of kWorkspaceOrderChunk, `last` one too or the orientations' count (else
/// std::invalid_argument). Added in order into a WorkspaceSum, the parts give workspace_gci's
/// result exactly, however the orientations were cut.
WorkspacePart workspace_gci_part(const Model& model, Data& data,
                                 const std::vector<Eigen::Matrix3d>& orientations,
                                 const EvalOptions& opts, std::size_t first, std::size_t last,
                                 std::span<const std::uint32_t> order = {});

/// workspace_gci's result from its parts, added in the orientations' order (1/kappa summed one
/// by one, as workspace_gci sums them).
class WorkspaceSum {
 public:
  explicit WorkspaceSum(std::size_t orientations) : n_(orientations) {}
  /// Adds the next part (it must start where the last one ended: else std::invalid_argument).
  void add(const WorkspacePart& p);
  std::size_t added() const { return next_; }
  /// Once every orientation is added (else std::logic_error).
  WorkspaceResult result() const;

 private:
  std::size_t n_, next_ = 0, reachable_ = 0;
  double sum_ = 0;
  double clearance_deg_ = std::numeric_limits<double>::infinity();
};

}  // namespace spm
