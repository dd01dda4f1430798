// Exact design gradients of the trajectory metrics (docs/CONVENTIONS.md section 7) by forward-mode
// AD through the same kinematics and dynamics as the fast path (spm/ad.hpp duals over the design
// parameters), with the per-sample quantities that max-type metrics need in epigraph form.
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>
#include <vector>

#include "spm/ad.hpp"
#include "spm/clearance.hpp"
#include "spm/dynamics.hpp"
#include "spm/evaluate.hpp"
#include "spm/kinematics.hpp"
#include "spm/model.hpp"

namespace spm {

/// Up to 8 design directions: the 8 numeric design parameters.
constexpr int kMaxDesignDirections = 8;
using DesignDual = ad::Dual<double, kMaxDesignDirections>;

/// Per-sample values with their design gradients, and the smooth trajectory metrics.
struct TrajectoryGradient {
  std::vector<Eigen::Matrix<DesignDual, 3, 1>> tau;       ///< per sample
  std::vector<Eigen::Matrix<DesignDual, 3, 1>> serial;    ///< serial measures per sample
  std::vector<Eigen::Matrix<DesignDual, 3, 1>> thetadot;  ///< joint rates per sample
  std::vector<DesignDual> cond, parallel;                 ///< per sample
  /// Link clearance per sample, deg (docs/CONVENTIONS.md section 9): the active pair's distance
  /// (the pair of the smallest one), 0 with derivative 0 where links cross.
  std::vector<DesignDual> link_clearance_deg;
  DesignDual rms_torque, mean_inverse_cond, energy, moving_mass;
  /// Over the split samples.
  DesignDual rms_tau_acc, rms_tau_vel, rms_tau_grav, rms_tau_split, gravity_rms_share;
};

/// Gradients of the metrics of a trajectory that evaluate_trajectory() found feasible, with
/// `params` seeded (directions set on the parameters that vary). The values (`.v`) equal the
/// double path's. Samples are processed in parallel by the caller-provided `for_each`
/// (signature void(size_t n, F f) calling f(k) for every k), then reduced in sample order, so the
/// result does not depend on the thread count.
template <class ForEach>
void trajectory_gradient(const DesignParamsTpl<DesignDual>& params,
                         std::span<const PoseSample> samples, const EvalOptions& opts,
                         TrajectoryGradient& out, ForEach&& for_each) {
  throw_if_invalid(opts.validate(), "EvalOptions");
  using S = DesignDual;
  using V3 = Eigen::Matrix<S, 3, 1>;
  const ModelTpl<S> model(params, true);
  const std::size_t n = samples.size();
  out.tau.assign(n, V3::Zero());
  out.serial.assign(n, V3::Zero());
  out.thetadot.assign(n, V3::Zero());
  out.cond.assign(n, S(0));
  out.parallel.assign(n, S(0));
  out.link_clearance_deg.assign(n, S(0));
  std::vector<V3> acc(n, V3::Zero()), vel(n, V3::Zero()), grav(n, V3::Zero());
  std::vector<S> power(n, S(0));
  std::vector<char> split(n, 0);
  for_each(n, [&](std::size_t k) {
    const PoseSample& s = samples[k];
    DataTpl<S> d(model);
    inverse_kinematics_axes(model, d, s.Rp.template cast<S>());
    out.link_clearance_deg[k] = link_clearance(model, d).degrees();
    jacobian(model, d);
    condition_number(model, d);
    rates(model, d, s.omega.template cast<S>(), s.omegadot.template cast<S>());
    inverse_dynamics(model, d);
    out.tau[k] = d.tau;
    out.serial[k] = d.serial_measure;
    out.thetadot[k] = d.thetadot;
    out.cond[k] = d.cond;
    out.parallel[k] = d.parallel_measure;
    S p(0);
    for (int i = 0; i < 3; ++i) p += abs(d.tau[i] * d.thetadot[i]);
    power[k] = p;
    if (split_defined_at(s, opts)) {
      dynamics_split(model, d, s.accel.template cast<S>());
      acc[k] = d.tau_acc;
      vel[k] = d.tau_vel;
      grav[k] = d.tau_grav;
      split[k] = 1;
    }
  });
  S sum_sq(0), inv(0), energy(0), sa(0), sv(0), sg(0), st(0);
  std::size_t ns = 0;
  for (std::size_t k = 0; k < n; ++k) {
    sum_sq += out.tau[k].squaredNorm();
    inv += S(1) / out.cond[k];
    if (k > 0) energy += S(0.5 * (samples[k].t - samples[k - 1].t)) * (power[k] + power[k - 1]);
    if (split[k]) {
      ++ns;
      sa += acc[k].squaredNorm();
      sv += vel[k].squaredNorm();
      sg += grav[k].squaredNorm();
      st += out.tau[k].squaredNorm();
    }
  }
  // sqrt with the norm's subgradient 0 at 0 (a term that vanishes on every sample, e.g. the
  // velocity term of a trajectory at rest): sqrt's derivative 1/(2 sqrt) would give 0 * inf.
  auto root = [](const S& a) { return a.v > 0 ? sqrt(a) : S(0); };
  const double N = static_cast<double>(n);
  out.rms_torque = root(sum_sq / S(3.0 * N));
  out.mean_inverse_cond = inv / S(N);
  out.energy = energy;
  out.moving_mass = model.moving_mass;
  if (ns > 0) {
    const double n3 = 3.0 * static_cast<double>(ns);
    out.rms_tau_acc = root(sa / S(n3));
    out.rms_tau_vel = root(sv / S(n3));
    out.rms_tau_grav = root(sg / S(n3));
    out.rms_tau_split = root(st / S(n3));
    // As evaluate_trajectory: 0 where the total vanishes on every split sample.
    out.gravity_rms_share = out.rms_tau_split.v > 0 ? out.rms_tau_grav / out.rms_tau_split : S(0);
  }
}

/// Gradient of the GCI over `orientations` (unreachable or singular ones count 0, as in
/// workspace_gci; the count is piecewise constant, so its derivative is 0 between changes).
template <class ForEach>
DesignDual workspace_gci_gradient(const DesignParamsTpl<DesignDual>& params,
                                  const std::vector<Eigen::Matrix3d>& orientations,
                                  const EvalOptions& opts, ForEach&& for_each) {
  throw_if_invalid(opts.validate(), "EvalOptions");
  using S = DesignDual;
  const ModelTpl<S> model(params, true);
  std::vector<S> inv(orientations.size(), S(0));
  for_each(orientations.size(), [&](std::size_t k) {
    DataTpl<S> d(model);
    if (inverse_kinematics_axes(model, d, orientations[k].template cast<S>()) != KinStatus::Ok)
      return;
    jacobian(model, d);
    if (d.serial_measure.minCoeff().v < opts.serial_tol || d.serial_measure.minCoeff().v == 0 ||
        d.parallel_measure.v < opts.parallel_tol || d.parallel_measure.v == 0)
      return;
    inv[k] = S(1) / condition_number(model, d);
  });
  S sum(0);
  for (const S& x : inv) sum += x;
  return orientations.empty() ? S(0) : sum / S(static_cast<double>(orientations.size()));
}

}  // namespace spm
