#include "spm/evaluate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

namespace spm {

const char* to_string(KinStatus s) {
  switch (s) {
    case KinStatus::Ok:
      return "ok";
    case KinStatus::NoIkRoot:
      return "no_ik_root";
    case KinStatus::SerialSingularity:
      return "serial_singularity";
    case KinStatus::ParallelSingularity:
      return "parallel_singularity";
  }
  return "unknown";
}

const char* to_string(Reason r) {
  switch (r) {
    case Reason::None:
      return "none";
    case Reason::NonFiniteInput:
      return "non_finite";
    case Reason::NoIkRoot:
      return "no_ik_root";
    case Reason::SerialSingularity:
      return "serial_singularity";
    case Reason::ParallelSingularity:
      return "parallel_singularity";
    case Reason::BranchJump:
      return "branch_jump";
    case Reason::EmptyTrajectory:
      return "empty_trajectory";
  }
  return "unknown";
}

std::string Infeasibility::message() const {
  std::ostringstream os;
  os.precision(10);
  switch (reason) {
    case Reason::None:
      return "feasible";
    case Reason::NonFiniteInput:
      os << "non-finite pose, rate or result";
      break;
    case Reason::NoIkRoot:
      os << "no real inverse-kinematics root";
      break;
    case Reason::SerialSingularity:
      os << "serial singularity (|B_ii| below tolerance)";
      break;
    case Reason::ParallelSingularity:
      os << "parallel singularity (det A below tolerance, or changing sign since the previous "
            "sample)";
      break;
    case Reason::BranchJump:
      os << "leg left its branch between samples (mode change)";
      break;
    case Reason::EmptyTrajectory:
      return "the trajectory has no samples";
  }
  if (leg >= 0) os << " on leg " << leg + 1;
  os << " at t = " << t << " s";
  if (x.allFinite()) {
    os.precision(6);
    const double deg = 180.0 / std::numbers::pi;
    os << " (psi, phi, delta = " << x[0] * deg << ", " << x[1] * deg << ", " << x[2] * deg
       << " deg)";
  }
  return os.str();
}

std::vector<FieldIssue> EvalOptions::validate() const {
  std::vector<FieldIssue> e;
  auto check = [&](const char* field, double v, bool open_lo, double hi) {
    if (!(std::isfinite(v) && (open_lo ? v > 0 : v >= 0) && v <= hi))
      e.push_back({field, format_number(v) + " is out of range: expected a finite number " +
                              (open_lo ? "(0, " : "[0, ") + format_number(hi) + "]"});
  };
  check("serial_tol", serial_tol, false, 1);
  check("parallel_tol", parallel_tol, false, 1);
  check("split_sin_phi_tol", split_sin_phi_tol, false, 1);
  check("branch_jump_tol_rad", branch_jump_tol_rad, true, 2);
  return e;
}

namespace {
bool finite(const PoseSample& s) {
  return std::isfinite(s.t) && s.x.allFinite() && s.xdot.allFinite() && s.xddot.allFinite() &&
         s.omega.allFinite() && s.omegadot.allFinite() && s.accel.allFinite() && s.Rp.allFinite();
}
}  // namespace

SampleStatus evaluate_sample(const Model& model, Data& data, const PoseSample& s,
                             const EvalOptions& opts) {
  SampleStatus st;
  if (!finite(s)) {
    st.reason = Reason::NonFiniteInput;
    return st;
  }
  const KinStatus ik = inverse_kinematics_axes(model, data, s.Rp);
  if (ik != KinStatus::Ok) {
    st.reason = ik == KinStatus::NoIkRoot ? Reason::NoIkRoot : Reason::SerialSingularity;
    st.leg = data.ik_leg;
    return st;
  }
  if (opts.compute_angles) joint_angles(model, data);
  jacobian(model, data);
  for (int i = 0; i < 3; ++i)
    if (!(data.serial_measure[i] >= opts.serial_tol) || data.serial_measure[i] == 0) {
      st.reason = Reason::SerialSingularity;
      st.leg = i;
      return st;
    }
  if (!(data.parallel_measure >= opts.parallel_tol) || data.parallel_measure == 0) {
    st.reason = Reason::ParallelSingularity;
    return st;
  }
  condition_number(model, data);
  rates(model, data, s.omega, s.omegadot);
  inverse_dynamics(model, data);
  if (split_defined_at(s, opts)) {
    dynamics_split(model, data, s.accel);
    st.split_defined = true;
  }
  if (!data.tau.allFinite() || !std::isfinite(data.cond) || !data.thetadot.allFinite() ||
      (st.split_defined && !(data.tau_acc.allFinite() && data.tau_grav.allFinite())))
    st.reason = Reason::NonFiniteInput;
  return st;
}

void TimeSeries::clear() {
  t.clear();
  cond.clear();
  parallel.clear();
  serial.clear();
  link_clearance_deg.clear();
  x.clear();
  theta.clear();
  thetadot.clear();
  thetaddot.clear();
  tau.clear();
  tau_acc.clear();
  tau_vel.clear();
  tau_grav.clear();
  split_defined.clear();
}

void TimeSeries::reserve(std::size_t n) {
  t.reserve(n);
  cond.reserve(n);
  parallel.reserve(n);
  serial.reserve(n);
  link_clearance_deg.reserve(n);
  x.reserve(n);
  theta.reserve(n);
  thetadot.reserve(n);
  thetaddot.reserve(n);
  tau.reserve(n);
  tau_acc.reserve(n);
  tau_vel.reserve(n);
  tau_grav.reserve(n);
  split_defined.reserve(n);
}

namespace {
/// What evaluate_trajectory carries from sample to sample: the running sums and the previous
/// sample's power, time, intermediate axes and their rates, and det A.
class TrajectoryAccumulator {
 public:
  explicit TrajectoryAccumulator(Metrics& m) : m_(m) {
    m_.serial_margin = std::numeric_limits<double>::infinity();
    m_.parallel_margin = std::numeric_limits<double>::infinity();
    m_.min_cond = std::numeric_limits<double>::infinity();
    m_.link_clearance_deg = std::numeric_limits<double>::infinity();
  }

  /// Sample k against the previous one: a leg that left its branch or det A changing sign
  /// marks `st` infeasible. Fills `wdot`, the rates of the intermediate axes.
  void check_continuity(const Data& data, const PoseSample& s, std::size_t k, double jump_tol,
                        SampleStatus& st, std::array<Eigen::Vector3d, 3>& wdot) const {
    const double dt = s.t - prev_t_;
    for (int i = 0; i < 3; ++i) {
      wdot[i] = data.thetadot[i] * data.uxw[i];
      if (k > 0 &&
          (data.w[i] - prev_w_[i] - 0.5 * dt * (wdot[i] + prev_wdot_[i])).norm() > jump_tol) {
        st.reason = Reason::BranchJump;
        st.leg = i;
        break;
      }
    }
    // A is continuous along a branch: a sign change of det A proves a crossing.
    if (st.ok() && k > 0 && (data.detA > 0) != (prev_detA_ > 0))
      st.reason = Reason::ParallelSingularity;
  }

  /// Adds feasible sample k to the metrics and the sums; it becomes the previous sample.
  void add(const Data& data, const PoseSample& s, std::size_t k, bool split_defined,
           const std::array<Eigen::Vector3d, 3>& wdot, const LinkClearance& clearance,
           double clearance_deg) {
    ++m_.samples;
    if (clearance_deg < m_.link_clearance_deg) {
      m_.link_clearance_deg = clearance_deg;
      m_.link_clearance_at = {s.t, clearance.link_a, clearance.link_b};
    }
    for (int i = 0; i < 3; ++i) {
      const double a = std::abs(data.tau[i]);
      m_.peak_torque_per_joint_Nm[i] = std::max(m_.peak_torque_per_joint_Nm[i], a);
      sum_sq_[i] += a * a;
      m_.serial_margin = std::min(m_.serial_margin, data.serial_measure[i]);
      m_.peak_thetadot_rad_per_s = std::max(m_.peak_thetadot_rad_per_s, std::abs(data.thetadot[i]));
    }
    m_.parallel_margin = std::min(m_.parallel_margin, data.parallel_measure);
    m_.max_cond = std::max(m_.max_cond, data.cond);
    m_.min_cond = std::min(m_.min_cond, data.cond);
    sum_inv_cond_ += 1.0 / data.cond;
    if (split_defined) {
      ++m_.split_samples;
      sum_sq_acc_ += data.tau_acc.squaredNorm();
      sum_sq_vel_ += data.tau_vel.squaredNorm();
      sum_sq_grav_ += data.tau_grav.squaredNorm();
      sum_sq_split_ += data.tau.squaredNorm();
    }
    const double power = data.tau.cwiseProduct(data.thetadot).cwiseAbs().sum();
    if (k > 0) m_.energy_J += 0.5 * (s.t - prev_t_) * (power + prev_power_);
    prev_power_ = power;
    prev_t_ = s.t;
    prev_w_ = data.w;
    prev_wdot_ = wdot;
    prev_detA_ = data.detA;
  }

  /// The metrics made of the sums: peak and RMS torques, mean inverse condition, split RMS.
  void finish() {
    if (m_.samples > 0) {
      const double n = static_cast<double>(m_.samples);
      m_.peak_torque_Nm = m_.peak_torque_per_joint_Nm.maxCoeff();
      m_.rms_torque_per_joint_Nm = (sum_sq_ / n).cwiseSqrt();
      m_.rms_torque_Nm = std::sqrt(sum_sq_.sum() / (3.0 * n));
      m_.mean_inverse_cond = sum_inv_cond_ / n;
    } else {
      m_.serial_margin = m_.parallel_margin = m_.min_cond = m_.link_clearance_deg = 0;
    }
    if (m_.split_samples > 0) {
      const double n3 = 3.0 * static_cast<double>(m_.split_samples);
      m_.rms_tau_acc_Nm = std::sqrt(sum_sq_acc_ / n3);
      m_.rms_tau_vel_Nm = std::sqrt(sum_sq_vel_ / n3);
      m_.rms_tau_grav_Nm = std::sqrt(sum_sq_grav_ / n3);
      m_.rms_tau_split_Nm = std::sqrt(sum_sq_split_ / n3);
      m_.gravity_rms_share =
          m_.rms_tau_split_Nm > 0 ? m_.rms_tau_grav_Nm / m_.rms_tau_split_Nm : 0.0;
    }
  }

  /// Time of the last sample added (0 before any).
  double prev_t() const { return prev_t_; }

 private:
  Metrics& m_;
  Eigen::Vector3d sum_sq_ = Eigen::Vector3d::Zero();
  double sum_sq_acc_ = 0, sum_sq_vel_ = 0, sum_sq_grav_ = 0, sum_sq_split_ = 0, sum_inv_cond_ = 0;
  double prev_power_ = 0, prev_t_ = 0, prev_detA_ = 0;
  std::array<Eigen::Vector3d, 3> prev_w_, prev_wdot_;
};

/// One evaluation of a trajectory fed a block of samples at a time: the per-sample checks, the
/// continuity checks across samples and blocks, the metrics and the sink.
class TrajectoryRun {
 public:
  TrajectoryRun(const Model& model, Data& data, const EvalOptions& opts, SampleSink* sink)
      : model_(model), data_(data), opts_(opts), o_(opts), sink_(sink), acc_(ev_.metrics) {
    throw_if_invalid(opts.validate(), "EvalOptions");
    ev_.metrics.moving_mass_kg = model.moving_mass;
    o_.compute_angles = sink != nullptr;
  }

  /// The next block of samples; false once the evaluation is over (an infeasible sample, or a
  /// stop read before this block, which is then left out).
  bool feed(std::span<const PoseSample> block) {
    if (done_) return false;
    if (opts_.stop && k_ > 0 && opts_.stop->load(std::memory_order_relaxed) != 0) {
      ev_.stopped = true;
      done_ = true;
      return false;
    }
    for (const PoseSample& s : block) {
      SampleStatus st = evaluate_sample(model_, data_, s, o_);
      std::array<Eigen::Vector3d, 3> wdot;
      if (st.ok()) acc_.check_continuity(data_, s, k_, opts_.branch_jump_tol_rad, st, wdot);
      if (!st.ok()) {
        ev_.infeasibility = {st.reason, s.t, st.leg, s.x};
        done_ = true;
        return false;
      }
      // The link clearance (section 9) of the feasible sample: its axes are those of the IK.
      const LinkClearance clearance = link_clearance(model_, data_);
      const double clearance_deg = clearance.degrees();
      acc_.add(data_, s, k_, st.split_defined, wdot, clearance, clearance_deg);
      if (sink_) sink_->add(s, data_, st.split_defined, clearance_deg);
      last_x_ = s.x;
      ++k_;
    }
    return true;
  }

  /// The evaluation, after the last block (`total`: the trajectory's samples).
  Evaluation finish(std::size_t total) {
    Metrics& m = ev_.metrics;
    ev_.feasible = !ev_.stopped && ev_.infeasibility.reason == Reason::None;
    acc_.finish();
    if (ev_.stopped) return ev_;  // neither feasible nor infeasible: not finished
    if (total == 0) {
      ev_.feasible = false;
      ev_.infeasibility = {Reason::EmptyTrajectory, 0.0, -1};
    } else if (ev_.feasible && !all_finite(m)) {  // e.g. absurd densities overflowing a sum
      ev_.feasible = false;
      ev_.infeasibility = {Reason::NonFiniteInput, acc_.prev_t(), -1, last_x_};
    }
    return ev_;
  }

 private:
  const Model& model_;
  Data& data_;
  const EvalOptions& opts_;
  EvalOptions o_;
  SampleSink* sink_;
  Evaluation ev_;
  TrajectoryAccumulator acc_;
  std::size_t k_ = 0;
  bool done_ = false;
  Eigen::Vector3d last_x_ = Eigen::Vector3d::Zero();
};
}  // namespace

void TimeSeriesSink::add(const PoseSample& s, const Data& data, bool split_defined,
                         double clearance_deg) {
  TimeSeries& series = series_;
  series.t.push_back(s.t);
  series.x.push_back(s.x);
  series.theta.push_back(data.theta);
  series.thetadot.push_back(data.thetadot);
  series.thetaddot.push_back(data.thetaddot);
  series.tau.push_back(data.tau);
  series.cond.push_back(data.cond);
  series.parallel.push_back(data.parallel_measure);
  series.serial.push_back(data.serial_measure);
  series.link_clearance_deg.push_back(clearance_deg);
  series.split_defined.push_back(split_defined ? 1 : 0);
  const Eigen::Vector3d undefined =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  series.tau_acc.push_back(split_defined ? data.tau_acc : undefined);
  series.tau_vel.push_back(split_defined ? data.tau_vel : undefined);
  series.tau_grav.push_back(split_defined ? data.tau_grav : undefined);
}

Evaluation evaluate_trajectory(const Model& model, Data& data, std::span<const PoseSample> samples,
                               const EvalOptions& opts, SampleSink* sink) {
  TrajectoryRun run(model, data, opts, sink);
  // Blocks of kStopCheckSamples samples: the cancellation flag is read between blocks only.
  for (std::size_t b = 0; b < samples.size(); b += kStopCheckSamples)
    if (!run.feed(samples.subspan(b, std::min(kStopCheckSamples, samples.size() - b)))) break;
  return run.finish(samples.size());
}

Evaluation evaluate_trajectory(const Model& model, Data& data, std::span<const PoseSample> samples,
                               const EvalOptions& opts, TimeSeries* series) {
  if (!series)
    return evaluate_trajectory(model, data, samples, opts, static_cast<SampleSink*>(nullptr));
  series->clear();
  series->reserve(samples.size());
  TimeSeriesSink sink(*series);
  return evaluate_trajectory(model, data, samples, opts, &sink);
}

Evaluation evaluate_trajectory(const Model& model, Data& data, const Trajectory& traj,
                               const TimeGrid& grid, const EvalOptions& opts, SampleSink* sink) {
  GridSampler sampler(traj, grid);
  TrajectoryRun run(model, data, opts, sink);
  std::vector<PoseSample> block;
  block.reserve(kStopCheckSamples);
  while (sampler.next(kStopCheckSamples, block))
    if (!run.feed(block)) break;
  return run.finish(sampler.size());
}

}  // namespace spm
