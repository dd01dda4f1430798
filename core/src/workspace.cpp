#include "spm/workspace.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "spm/clearance.hpp"
#include "spm/halton.hpp"
#include "spm/validation.hpp"

namespace spm {

std::vector<FieldIssue> WorkspaceRegion::validate() const {
  std::vector<FieldIssue> e;
  if (!kTiltRange.contains(tilt_max))
    e.push_back(
        {"tilt_max", out_of_range_message(format_number(tilt_max), kTiltRange, "rad"), kTiltRange});
  if (!std::isfinite(torsion_lo))
    e.push_back({"torsion_lo", format_number(torsion_lo) + " rad must be finite"});
  if (!std::isfinite(torsion_hi))
    e.push_back({"torsion_hi", format_number(torsion_hi) + " rad must be finite"});
  else if (std::isfinite(torsion_lo) && !(torsion_hi >= torsion_lo))
    e.push_back({"torsion_hi",
                 "[" + format_number(torsion_lo) + ", " + format_number(torsion_hi) +
                     "] rad must have torsion_lo <= torsion_hi",
                 ValueRange{torsion_lo, std::numeric_limits<double>::infinity(), false, false}});
  if (samples < kMinSamples || samples > kMaxSamples)
    e.push_back({"samples", std::to_string(samples) + " is out of range: expected an integer in [" +
                                std::to_string(kMinSamples) + ", " + std::to_string(kMaxSamples) +
                                "]"});
  return e;
}

namespace {
Eigen::Matrix3d rz(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return R;
}
Eigen::Matrix3d ry(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return R;
}
}  // namespace

std::vector<Eigen::Matrix3d> workspace_orientations(const WorkspaceRegion& region) {
  throw_if_invalid(region.validate(), "WorkspaceRegion");
  std::vector<Eigen::Matrix3d> out;
  out.reserve(region.samples);
  const double c_min = std::cos(region.tilt_max);
  for (std::size_t k = 1; k <= region.samples; ++k) {
    const double tilt = std::acos(1.0 - halton(k, 2) * (1.0 - c_min));
    const double az = 2.0 * std::numbers::pi * halton(k, 3);
    const double tor = region.torsion_lo + (region.torsion_hi - region.torsion_lo) * halton(k, 5);
    out.push_back(rz(az) * ry(tilt) * rz(-az) * rz(tor));
  }
  return out;
}

WorkspaceResult workspace_gci(const Model& model, Data& data,
                              const std::vector<Eigen::Matrix3d>& orientations,
                              const EvalOptions& opts) {
  WorkspaceResult r;
  r.samples = orientations.size();
  double sum = 0;
  std::size_t reachable = 0;
  double clearance_deg = std::numeric_limits<double>::infinity();
  for (const Eigen::Matrix3d& R : orientations) {
    if (inverse_kinematics_axes(model, data, R) != KinStatus::Ok) continue;
    clearance_deg = std::min(clearance_deg, link_clearance(model, data).degrees());
    jacobian(model, data);
    ++reachable;
    if (data.serial_measure.minCoeff() < opts.serial_tol || data.serial_measure.minCoeff() == 0 ||
        data.parallel_measure < opts.parallel_tol || data.parallel_measure == 0)
      continue;  // singular: 1/kappa = 0
    const double kappa = condition_number(model, data);
    if (std::isfinite(kappa)) sum += 1.0 / kappa;
  }
  if (r.samples > 0) {
    r.gci = sum / static_cast<double>(r.samples);
    r.reachable_share = static_cast<double>(reachable) / static_cast<double>(r.samples);
  }
  r.link_clearance_deg = reachable > 0 ? clearance_deg : 0.0;
  return r;
}

}  // namespace spm
