// Per-sample and whole-trajectory evaluation: torques, split, conditioning, and the metrics
// of docs/CONVENTIONS.md section 7, with an infeasibility status (reason, time, leg) instead of
// NaN.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "spm/clearance.hpp"
#include "spm/dynamics.hpp"
#include "spm/kinematics.hpp"
#include "spm/model.hpp"
#include "spm/simd.hpp"
#include "spm/trajectory.hpp"
#include "spm/validation.hpp"

namespace spm {

using Data = DataTpl<double>;

struct EvalOptions {
  /// A leg whose serial_measure |B_ii|/(sin a1 sin a2) falls below this is singular.
  double serial_tol = 1e-6;
  /// The pose is parallel-singular when |det A| / sin(a2)^3 falls below this.
  double parallel_tol = 1e-6;
  /// The split is undefined where |sin(phi)| falls below this (the Euler rates degenerate).
  double split_sin_phi_tol = 1e-6;
  /// Between consecutive samples, |w_k - w_{k-1} - dt (wdot_k + wdot_{k-1})/2| (the
  /// trapezoidal prediction of the intermediate axis, wdot = thetadot u x w) above this means
  /// the leg left its branch (a mode change between samples); a chord on the unit sphere,
  /// about the angle in rad for small values.
  double branch_jump_tol_rad = 0.1;
  /// Compute tau_acc, tau_vel, tau_grav (costs about a fifth more per sample).
  bool compute_split = true;
  /// evaluate_sample: fill data.theta (three atan2). evaluate_trajectory sets it itself: the
  /// angles are needed only for its time series.
  bool compute_angles = true;
  /// evaluate_trajectory: the instruction set of its vectorized kernel (spm/simd.hpp); Auto is
  /// the processor's best (or SPM_SIMD's), Scalar the reference path of evaluate_sample alone.
  /// Both give the same feasibility, reasons, times and legs, and metrics equal to rounding
  /// (tests/core/test_simd.cpp); evaluate_sample is always scalar.
  SimdIsa simd = SimdIsa::Auto;
  /// Cancellation: when set, evaluate_trajectory reads it every kStopCheckSamples samples and,
  /// once it is non-zero, returns at once with Evaluation::stopped (the results are then
  /// partial). Never read per sample; null (the default) evaluates every sample.
  const std::atomic<int>* stop = nullptr;
  /// Every problem, each with its field; empty when valid. The tolerances lie in [0, 1] (the
  /// measures they bound are at most 1), branch_jump_tol_rad in (0, 2] (a chord on the unit
  /// sphere). evaluate_trajectory and trajectory_gradient refuse invalid options.
  std::vector<FieldIssue> validate() const;
};

enum class Reason {
  None,
  NonFiniteInput,
  NoIkRoot,
  SerialSingularity,
  ParallelSingularity,
  BranchJump,
  EmptyTrajectory
};
const char* to_string(Reason r);  ///< snake_case, e.g. "no_ik_root"

struct Infeasibility {
  Reason reason = Reason::None;
  double t = 0;  ///< s
  int leg = -1;  ///< 0-based; -1 when it concerns the whole mechanism
  /// The pose there: ZXZ Euler angles (psi, phi, delta), rad; NaN when not known (a design
  /// error, an empty trajectory, a record written before the pose was kept).
  Eigen::Vector3d x = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// "no real inverse-kinematics root on leg 2 at t = 1.25 s (psi, phi, delta = 10, -20.5, 3
  /// deg)"
  std::string message() const;
};

struct SampleStatus {
  Reason reason = Reason::None;
  int leg = -1;
  bool split_defined = false;
  bool ok() const { return reason == Reason::None; }
};

/// Whether the paper's split is computed at this sample: asked for, and |sin(phi)| at least
/// split_sin_phi_tol and not 0 (docs/CONVENTIONS.md section 5: undefined at sin(phi) = 0). The
/// value path and the gradient path both ask this, so they leave out the same samples.
inline bool split_defined_at(const PoseSample& s, const EvalOptions& opts) {
  return opts.compute_split && std::abs(s.sin_phi) >= opts.split_sin_phi_tol && s.sin_phi != 0;
}

/// One sample: inverse_kinematics, jacobian, condition_number, rates, inverse_dynamics and,
/// when asked and defined, dynamics_split. Fills every field of `data`; allocation-free.
SampleStatus evaluate_sample(const Model& model, Data& data, const PoseSample& s,
                             const EvalOptions& opts);

/// Where a trajectory's link clearance is smallest (docs/CONVENTIONS.md section 9): the first
/// sample where it is attained and the pair of links there (link indices of spm/clearance.hpp,
/// link_name() names them). Unknown (NaN, -1) before any sample.
struct LinkClearanceAt {
  double t_s = std::numeric_limits<double>::quiet_NaN();
  int link_a = -1, link_b = -1;
};

struct Metrics {
  std::size_t samples = 0;        ///< samples evaluated
  std::size_t split_samples = 0;  ///< of which the split is defined
  double peak_torque_Nm = 0;
  Eigen::Vector3d peak_torque_per_joint_Nm = Eigen::Vector3d::Zero();
  double rms_torque_Nm = 0;  ///< over joints and samples
  Eigen::Vector3d rms_torque_per_joint_Nm = Eigen::Vector3d::Zero();
  double max_cond = 0, min_cond = 0;
  double mean_inverse_cond = 0;
  double energy_J = 0;         ///< trapezoidal integral of sum |tau_i thetadot_i|
  double serial_margin = 0;    ///< min over samples and legs of |B_ii|/(sin a1 sin a2)
  double parallel_margin = 0;  ///< min over samples of |det A| / sin(a2)^3
  double moving_mass_kg = 0;
  /// RMS over joints and split samples of each term, and of the total over the same samples.
  double rms_tau_acc_Nm = 0, rms_tau_vel_Nm = 0, rms_tau_grav_Nm = 0, rms_tau_split_Nm = 0;
  /// rms_tau_grav_Nm / rms_tau_split_Nm: the share of the gravity term in the RMS torque.
  double gravity_rms_share = 0;
  double peak_thetadot_rad_per_s = 0;
  /// min over samples and the pairs of links model.params().link_layers checks of the arcs'
  /// geodesic distance, deg (section 9); 0 where links cross.
  double link_clearance_deg = 0;
  /// Where link_clearance_deg is attained. Not a metric (no row of the metric table, so not in
  /// the table-driven outputs nor the store's columns).
  LinkClearanceAt link_clearance_at;
};

/// The vectorized kernel's constants of `model` (formed as the scalar path forms them) with the
/// tolerances of `opts`.
simd::ModelConsts simd_model_consts(const Model& model, const EvalOptions& opts);

/// Column j of the kernel's inputs: the orientation R (a pose of the workspace; the rates and
/// accelerations are left as they are).
inline void simd_pack_orientation(simd::Block& b, int j, const Eigen::Matrix3d& R) {
  const double* r = R.data();  // column-major, as the kernel reads it
  for (int e = 0; e < 9; ++e) b.in[simd::kRp + e][j] = r[e];
}

/// Column j of the kernel's inputs: sample s's orientation, omega, omegadot and accel (the
/// acceleration term's share of omegadot).
inline void simd_pack_sample(simd::Block& b, int j, const PoseSample& s) {
  simd_pack_orientation(b, j, s.Rp);
  for (int e = 0; e < 3; ++e) {
    b.in[simd::kOmega + e][j] = s.omega[e];
    b.in[simd::kOmegadot + e][j] = s.omegadot[e];
    b.in[simd::kAccel + e][j] = s.accel[e];
  }
}

/// True when every field is finite (every row of the metric table, spm/metric_table.hpp).
bool all_finite(const Metrics& m);

/// Time series, one entry per evaluated sample; tau_* hold NaN where the split is undefined
/// (split_defined[k] == 0), so a writer must check the flag.
struct TimeSeries {
  std::vector<double> t, cond;
  std::vector<double> parallel;            ///< parallel measure per sample
  std::vector<Eigen::Vector3d> serial;     ///< serial measures per sample
  std::vector<double> link_clearance_deg;  ///< link clearance per sample, deg (section 9)
  std::vector<Eigen::Vector3d> x, theta, thetadot, thetaddot, tau, tau_acc, tau_vel, tau_grav;
  std::vector<char> split_defined;
  void clear();
  void reserve(std::size_t n);
};

struct Evaluation {
  bool feasible = false;
  /// EvalOptions::stop asked to stop before the last sample: not feasible and not infeasible
  /// either (infeasibility.reason is None); metrics and series cover the samples evaluated.
  bool stopped = false;
  Infeasibility infeasibility;  ///< when not feasible: the first infeasible sample
  Metrics metrics;              ///< over the samples before it when not feasible
};

/// How often evaluate_trajectory reads EvalOptions::stop: every this many samples.
inline constexpr std::size_t kStopCheckSamples = 4096;

/// Receives evaluate_trajectory's feasible samples in order, as they are evaluated: what a
/// TimeSeries holds of each, without keeping them (a writer that streams them to a file, a
/// bounded summary). `data` is the sample's workspace, valid during the call only; the split
/// terms are set only where `split_defined`. On the vectorized path (EvalOptions::simd) only
/// these fields of `data` are set: Rp, v, w, n_prox, n_dist, uxw, cos_theta, sin_theta, theta,
/// Bdiag, serial_measure, parallel_measure, detA, cond, thetadot, thetaddot, tau and the split.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void add(const PoseSample& s, const Data& data, bool split_defined,
                   double clearance_deg) = 0;
};

/// The sink that appends to a TimeSeries (NaN split terms where the split is undefined).
class TimeSeriesSink final : public SampleSink {
 public:
  explicit TimeSeriesSink(TimeSeries& series) : series_(series) {}
  void add(const PoseSample& s, const Data& data, bool split_defined,
           double clearance_deg) override;

 private:
  TimeSeries& series_;
};

/// Evaluates every sample, stopping at the first infeasible one. Fills `series` if given.
/// Each feasible sample also gets its link clearance (spm/clearance.hpp, after the IK), for
/// link_clearance_deg, link_clearance_at and the series' link_clearance_deg.
/// Besides the per-sample checks: det A changing sign between two samples is a parallel
/// singularity crossed (reported at the later sample); a metric that overflows is reported as
/// non_finite at the last sample; no samples at all is empty_trajectory.
Evaluation evaluate_trajectory(const Model& model, Data& data, std::span<const PoseSample> samples,
                               const EvalOptions& opts, TimeSeries* series = nullptr);

/// The same, each feasible sample given to `sink` (when not null) instead of a TimeSeries.
Evaluation evaluate_trajectory(const Model& model, Data& data, std::span<const PoseSample> samples,
                               const EvalOptions& opts, SampleSink* sink);

/// The same evaluation of the samples of `grid` on `traj`, made a block of kStopCheckSamples at
/// a time (GridSampler): memory of one block whatever the grid's length, and the numbers of
/// evaluate_trajectory(model, data, sample(traj, grid), opts, sink). Throws as sample() does.
Evaluation evaluate_trajectory(const Model& model, Data& data, const Trajectory& traj,
                               const TimeGrid& grid, const EvalOptions& opts,
                               SampleSink* sink = nullptr);

}  // namespace spm
