#include "spm/evaluate.hpp"

#include "clearance_screen.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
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

simd::ModelConsts simd_model_consts(const Model& model, const EvalOptions& opts) {
  simd::ModelConsts c{};
  c.c_a1 = model.c_a1;
  c.s_a1 = model.s_a1;
  c.c_a2 = model.c_a2;
  c.s_a2 = model.s_a2;
  auto put = [](double(&d)[3], const Eigen::Vector3d& v) {
    for (int e = 0; e < 3; ++e) d[e] = v[e];
  };
  for (int i = 0; i < 3; ++i) {
    put(c.u[i], model.u[i]);
    put(c.x[i], model.x[i]);
    put(c.y[i], model.y[i]);
    put(c.v0[i], model.v0[i]);
    c.mode[i] = static_cast<double>(model.mode[i]);
    c.proximal_axial_inertia[i] = model.proximal_axial_inertia[i];
    for (int k = 0; k < 3; ++k) c.carried_inertia[i][k] = model.carried_inertia(i, k);
  }
  put(c.mg_P, model.platform_mass * model.gravity);
  put(c.mg_1, model.proximal.mass * model.gravity);
  put(c.mg_2, model.distal.mass * model.gravity);
  put(c.mg_L, model.payload_mass * model.gravity);
  put(c.platform_com, model.platform_com);
  put(c.payload_com, model.payload_com);
  c.prox_com_e = model.proximal.com_e;
  c.prox_com_n = model.proximal.com_n;
  c.dist_a = model.distal.a;
  c.dist_com_e = model.distal.com_e;
  c.dist_com_n = model.distal.com_n;
  c.dist_k = model.distal.k;
  c.dist_s_ee = model.distal.s_ee;
  c.dist_s_nn = model.distal.s_nn;
  c.dist_s_en = model.distal.s_en;
  c.serial_tol = opts.serial_tol;
  c.parallel_tol = opts.parallel_tol;
  c.sa1sa2 = model.s_a1 * model.s_a2;
  c.sa2_cubed = model.s_a2 * model.s_a2 * model.s_a2;
  return c;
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
      : model_(model),
        data_(data),
        opts_(opts),
        o_(opts),
        sink_(sink),
        acc_(ev_.metrics),
        isa_(resolve_simd_isa(opts.simd)) {
    throw_if_invalid(opts.validate(), "EvalOptions");
    ev_.metrics.moving_mass_kg = model.moving_mass;
    o_.compute_angles = sink != nullptr;
    if (isa_ != SimdIsa::Scalar) {
      consts_ = simd_model_consts(model, opts);
      block_ = std::make_unique<simd::Block>();
    }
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
    if (isa_ == SimdIsa::Scalar) {
      for (const PoseSample& s : block)
        if (!add(s, evaluate_sample(model_, data_, s, o_))) return false;
      return true;
    }
    for (std::size_t b = 0; b < block.size(); b += simd::kBlock) {
      const int n = static_cast<int>(std::min<std::size_t>(simd::kBlock, block.size() - b));
      const std::span<const PoseSample> part = block.subspan(b, static_cast<std::size_t>(n));
      pack(part);
      simd::evaluate_block(isa_, consts_, *block_, n, o_.compute_split);
      for (int j = 0; j < n; ++j) {
        const PoseSample& s = part[static_cast<std::size_t>(j)];
        // A lane the kernel did not settle (or a non-finite input) is the scalar path's.
        const SampleStatus st = block_->ok[j] == 1.0 && input_ok_[static_cast<std::size_t>(j)]
                                    ? unpack(s, j)
                                    : evaluate_sample(model_, data_, s, o_);
        if (!add(s, st)) return false;
      }
    }
    return true;
  }

  /// Sample s evaluated (status st, data_ filled): the continuity checks, the clearance, the
  /// metrics and the sink. False (and the evaluation over) when it is infeasible.
  bool add(const PoseSample& s, SampleStatus st) {
    std::array<Eigen::Vector3d, 3> wdot;
    if (st.ok()) acc_.check_continuity(data_, s, k_, opts_.branch_jump_tol_rad, st, wdot);
    if (!st.ok()) {
      ev_.infeasibility = {st.reason, s.t, st.leg, s.x};
      done_ = true;
      return false;
    }
    // The link clearance (section 9) of the feasible sample: its axes are those of the IK.
    // Without a sink only its least value and where it is first attained are kept, so a sample
    // that provably cannot reach the least so far is not computed (clearance_screen).
    LinkClearance clearance;
    double clearance_deg = std::numeric_limits<double>::infinity();
    if (sink_ || !screen_.excludes(DataAxes{data_}, ev_.metrics.link_clearance_deg)) {
      clearance = link_clearance(model_, data_);
      clearance_deg = clearance.degrees();
      if (!sink_) screen_.reference(frames_of(data_), clearance_deg);
    }
    acc_.add(data_, s, k_, st.split_defined, wdot, clearance, clearance_deg);
    if (sink_) sink_->add(s, data_, st.split_defined, clearance_deg);
    last_x_ = s.x;
    ++k_;
    return true;
  }

  /// The kernel's inputs from `part` (at most kBlock samples); the columns past them repeat the
  /// last one. Fills input_ok_ (finite inputs).
  void pack(std::span<const PoseSample> part) {
    simd::Block& b = *block_;
    const int n = static_cast<int>(part.size());
    for (int j = 0; j < simd::kBlock; ++j) {
      const PoseSample& s = part[static_cast<std::size_t>(std::min(j, n - 1))];
      if (j < n) input_ok_[static_cast<std::size_t>(j)] = finite(s);
      simd_pack_sample(b, j, s);
    }
  }

  /// data_ from the kernel's lane j for sample s (the fields SampleSink documents), and its
  /// status: feasible, the split where split_defined_at.
  SampleStatus unpack(const PoseSample& s, int j) {
    const simd::Block& b = *block_;
    auto vec = [&](int col) {
      return Eigen::Vector3d(b.out[col][j], b.out[col + 1][j], b.out[col + 2][j]);
    };
    data_.Rp = s.Rp;
    for (int i = 0; i < 3; ++i) {
      data_.v[i] = vec(simd::kV + 3 * i);
      data_.w[i] = vec(simd::kW + 3 * i);
      data_.n_prox[i] = vec(simd::kNProx + 3 * i);
      data_.n_dist[i] = vec(simd::kNDist + 3 * i);
      data_.uxw[i] = vec(simd::kUxw + 3 * i);
    }
    data_.cos_theta = vec(simd::kCosTheta);
    data_.sin_theta = vec(simd::kSinTheta);
    data_.Bdiag = vec(simd::kBdiag);
    data_.serial_measure = vec(simd::kSerial);
    data_.parallel_measure = b.out[simd::kParallel][j];
    data_.detA = b.out[simd::kDetA][j];
    data_.cond = b.out[simd::kCond][j];
    data_.thetadot = vec(simd::kThetadot);
    data_.thetaddot = vec(simd::kThetaddot);
    data_.tau = vec(simd::kTau);
    data_.omega = s.omega;
    data_.omegadot = s.omegadot;
    data_.ik_status = KinStatus::Ok;
    data_.ik_leg = -1;
    if (o_.compute_angles) joint_angles(model_, data_);
    SampleStatus st;
    if (split_defined_at(s, o_)) {
      data_.tau_acc = vec(simd::kTauAcc);
      data_.tau_vel = vec(simd::kTauVel);
      data_.tau_grav = vec(simd::kTauGrav);
      st.split_defined = true;
    }
    return st;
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
  ClearanceScreen screen_;
  SimdIsa isa_;
  simd::ModelConsts consts_{};
  std::unique_ptr<simd::Block> block_;  // one per evaluation, not per sample
  std::array<bool, simd::kBlock> input_ok_{};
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
