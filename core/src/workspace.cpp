#include "spm/workspace.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "spm/halton.hpp"
#include "spm/validation.hpp"

namespace spm {

std::vector<std::string> WorkspaceRegion::validate() const {
  std::vector<std::string> e;
  if (!(tilt_max >= 0 && tilt_max <= std::numbers::pi))
    e.push_back("tilt_max = " + std::to_string(tilt_max) + " rad must be in [0, pi]");
  if (!std::isfinite(torsion_lo) || !std::isfinite(torsion_hi) || !(torsion_hi >= torsion_lo))
    e.push_back("torsion range [" + std::to_string(torsion_lo) + ", " + std::to_string(torsion_hi) +
                "] rad must be finite with lo <= hi");
  if (samples < 1) e.push_back("samples must be at least 1");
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
  for (const Eigen::Matrix3d& R : orientations) {
    if (inverse_kinematics_axes(model, data, R) != KinStatus::Ok) continue;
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
  return r;
}

}  // namespace spm
