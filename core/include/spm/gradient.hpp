// Exact design gradients of the trajectory metrics (docs/CONVENTIONS.md section 7) by forward-mode
// AD through the same kinematics and dynamics as the fast path (spm/ad.hpp duals over the design
// parameters), with the per-sample quantities that max-type metrics need in epigraph form.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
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
  /// Per sample: the mechanical power sum |tau_i thetadot_i| and the split terms (0 where the
  /// split is not defined, split[k] = 0).
  std::vector<DesignDual> power;
  std::vector<Eigen::Matrix<DesignDual, 3, 1>> tau_acc, tau_vel, tau_grav;
  std::vector<char> split;
  DesignDual rms_torque, mean_inverse_cond, energy, moving_mass;
  /// Over the split samples.
  DesignDual rms_tau_acc, rms_tau_vel, rms_tau_grav, rms_tau_split, gravity_rms_share;
};

/// What trajectory_gradient computes besides the torques, rates, conditioning, measures, power
/// and the smooth metrics of those (each on by default). A consumer that names no metric of a
/// part turns it off: its per-sample entries and metrics are then NaN (value and derivatives),
/// so that a use of them shows as a non-finite number, never as a silent zero.
struct GradientRequest {
  bool clearance = true;  ///< link_clearance_deg per sample (about a fifth of the cost)
  /// The split (where opts.compute_split and split_defined_at): tau_acc, tau_vel, tau_grav per
  /// sample and rms_tau_acc, rms_tau_vel, rms_tau_grav, rms_tau_split, gravity_rms_share.
  bool split = true;
};

/// NaN in the value and every derivative: what GradientRequest turned off.
inline DesignDual nan_dual() {
  DesignDual r(std::numeric_limits<double>::quiet_NaN());
  r.d.fill(std::numeric_limits<double>::quiet_NaN());
  return r;
}

/// The instruction set the per-sample gradient code runs with: the baseline build (x86-64 SSE2)
/// or a copy compiled for AVX-512 (its 8 derivative lanes fill one register), picked at run time
/// where the CPU and the OS support it. Both give the same numbers to the bit.
enum class GradientIsa { Baseline, Avx512 };

/// The fastest GradientIsa this CPU runs (Avx512 where __builtin_cpu_supports says so).
GradientIsa best_gradient_isa();

/// One sample of trajectory_gradient: fills out's per-sample entries k (tau, serial, thetadot,
/// cond, parallel, link_clearance_deg, power, tau_acc, tau_vel, tau_grav, split; the split terms
/// 0 where split_defined_at is false, NaN where `want` turns them off, split[k] 0 then; the
/// clearance NaN where `want` turns it off; every entry NaN, split[k] 0, at a pose without an IK
/// root, outside trajectory_gradient's precondition). Throws std::invalid_argument for Avx512
/// on a CPU without.
void trajectory_gradient_sample(const ModelTpl<DesignDual>& model, const PoseSample& s,
                                const EvalOptions& opts, TrajectoryGradient& out, std::size_t k,
                                GradientIsa isa, const GradientRequest& want = {});

/// Gradients of the metrics of a trajectory that evaluate_trajectory() found feasible, with
/// `params` seeded (directions set on the parameters that vary). The values (`.v`) equal the
/// double path's. Samples are processed in parallel by the caller-provided `for_each`
/// (signature void(size_t n, F f) calling f(k) for every k), then reduced in sample order, so the
/// result does not depend on the thread count (nor on `isa`). `want` turns parts off
/// (GradientRequest); what it keeps is the same to the bit either way.
template <class ForEach>
void trajectory_gradient(const DesignParamsTpl<DesignDual>& params,
                         std::span<const PoseSample> samples, const EvalOptions& opts,
                         TrajectoryGradient& out, ForEach&& for_each,
                         GradientIsa isa = best_gradient_isa(), const GradientRequest& want = {}) {
  throw_if_invalid(opts.validate(), "EvalOptions");
  using S = DesignDual;
  const ModelTpl<S> model(params, true);
  const std::size_t n = samples.size();
  // Every entry is written by trajectory_gradient_sample: resize keeps the storage of earlier
  // calls (no new pages per call).
  out.tau.resize(n);
  out.serial.resize(n);
  out.thetadot.resize(n);
  out.cond.resize(n);
  out.parallel.resize(n);
  out.link_clearance_deg.resize(n);
  out.power.resize(n);
  out.tau_acc.resize(n);
  out.tau_vel.resize(n);
  out.tau_grav.resize(n);
  out.split.resize(n);
  for_each(n, [&](std::size_t k) {
    trajectory_gradient_sample(model, samples[k], opts, out, k, isa, want);
  });
  const auto& acc = out.tau_acc;
  const auto& vel = out.tau_vel;
  const auto& grav = out.tau_grav;
  const auto& power = out.power;
  const auto& split = out.split;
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
  if (!want.split) {
    out.rms_tau_acc = out.rms_tau_vel = out.rms_tau_grav = out.rms_tau_split = nan_dual();
    out.gravity_rms_share = nan_dual();
  } else if (ns == 0) {  // as a fresh TrajectoryGradient (not an earlier call's numbers)
    out.rms_tau_acc = out.rms_tau_vel = out.rms_tau_grav = out.rms_tau_split = S(0);
    out.gravity_rms_share = S(0);
  } else {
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
