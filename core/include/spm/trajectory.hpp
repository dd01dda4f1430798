// Orientation trajectories with exact first and second derivatives: ZXZ Euler angles (the
// paper's harmonic form, section 4, and sampled angles through a not-a-knot cubic spline) and
// sampled unit quaternions interpolated on the unit sphere; uniform time grids and the
// design-independent pose samples (docs/CONVENTIONS.md sections 2, 6, 7).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "spm/validation.hpp"

namespace spm {

/// Everything about one instant that does not depend on the design, computed once.
struct PoseSample {
  double t = 0;
  Eigen::Vector3d x, xdot, xddot;  ///< Euler angles and derivatives
  Eigen::Matrix3d Rp;              ///< platform to base, Rz(psi) Rx(phi) Rz(delta)
  Eigen::Vector3d omega;           ///< base frame, dRp/dt = [omega]x Rp; G_T xdot, rad/s
  Eigen::Vector3d omegadot;        ///< G_T xddot + Gdot_T xdot, rad/s^2
  Eigen::Vector3d accel;           ///< G_T xddot (the acceleration term's share of omegadot)
  double sin_phi = 0;              ///< sin(x[1]); 0 where the Euler rates are undefined
};

/// The pose sample of Euler angles and their derivatives.
PoseSample make_pose_sample(double t, const Eigen::Vector3d& x, const Eigen::Vector3d& xdot,
                            const Eigen::Vector3d& xddot);

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  /// Euler angles (psi, phi, delta), rad, and their first and second time derivatives.
  virtual void evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                        Eigen::Vector3d& xddot) const = 0;
  /// Domain of definition, s.
  virtual double t_min() const = 0;
  virtual double t_max() const = 0;
  /// The pose at `t`. Default: make_pose_sample of evaluate(t) (the Euler path).
  virtual PoseSample pose(double t) const;
  /// sample() calls it for every sample after the first with the one before it, so that a
  /// trajectory whose angles are derived from the rotation makes them continuous (unwraps
  /// them); it changes `s.x` only. Default: nothing (the Euler angles are the trajectory's own).
  virtual void continue_angles(const PoseSample& /*previous*/, PoseSample& /*s*/) const {}
};

/// amplitude * fn(omega t + phase), rad, rad/s, rad.
struct HarmonicTerm {
  enum class Fn { Sin, Cos };
  Fn fn = Fn::Sin;
  double amplitude = 0, omega = 0, phase = 0;
};
/// offset + sum of terms, rad.
struct HarmonicAngle {
  double offset = 0;
  std::vector<HarmonicTerm> terms;
};

class HarmonicTrajectory final : public Trajectory {
 public:
  /// Throws std::invalid_argument naming the angle and term of every non-finite number.
  explicit HarmonicTrajectory(std::array<HarmonicAngle, 3> angles);
  /// The paper's trajectory (section 4), phases read as radians.
  static HarmonicTrajectory paper();
  void evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                Eigen::Vector3d& xddot) const override;
  double t_min() const override;
  double t_max() const override;
  const std::array<HarmonicAngle, 3>& angles() const { return angles_; }

 private:
  std::array<HarmonicAngle, 3> angles_;
};

/// Not-a-knot cubic spline through (t_k, y_k) (a line for 2 points, a parabola for 3).
class CubicSpline {
 public:
  CubicSpline() = default;
  CubicSpline(std::vector<double> t, std::vector<double> y);
  void evaluate(double t, double& y, double& dy, double& ddy) const;

 private:
  std::vector<double> t_, y_, m_;  // m_: second derivatives at the knots
};

/// Sampled Euler angles, interpolated per angle by CubicSpline.
class SplineTrajectory final : public Trajectory {
 public:
  /// Throws std::invalid_argument: fewer than 2 samples, non-finite values, sizes that differ,
  /// times not strictly increasing (naming the sample index).
  SplineTrajectory(std::vector<double> t, std::array<std::vector<double>, 3> x);
  void evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                Eigen::Vector3d& xddot) const override;
  double t_min() const override { return t0_; }
  double t_max() const override { return t1_; }

 private:
  double t0_ = 0, t1_ = 0;
  std::array<CubicSpline, 3> splines_;
};

/// R(q) of a unit quaternion q = (qw, qx, qy, qz): the rotation v -> q v q^* (Hamilton product).
Eigen::Matrix3d quaternion_rotation(const Eigen::Vector4d& q);

/// |sin(phi)| below which pose_from_rotation treats the pose as upright: the Euler rates there
/// would be of the order |omega| / sin(phi) and meaningless.
inline constexpr double kUprightSinPhi = 1e-12;

/// ZXZ angles (psi, phi, delta) of a rotation, phi = atan2(hypot(R13, R23), R33) in [0, pi],
/// psi = atan2(R13, -R23), delta = atan2(R31, R32), psi and delta in [-pi, pi]. Where
/// hypot(R13, R23) < `upright_sin_phi` only psi + delta (phi near 0) or psi - delta (phi near pi)
/// is defined: psi = atan2(R21, R11), delta = 0.
Eigen::Vector3d zxz_angles(const Eigen::Matrix3d& R, double upright_sin_phi = kUprightSinPhi);

/// The pose sample of a rotation Rp and its base-frame angular velocity and acceleration
/// (dRp/dt = [omega]x Rp): x = zxz_angles(Rp, kUprightSinPhi), sin_phi = sin(phi) and, where
/// it is at least kUprightSinPhi, xdot = G_T^-1 omega, accel = omegadot - Gdot_T xdot,
/// xddot = G_T^-1 accel. Below it the pose counts as upright: sin_phi = 0 (so the torque split
/// is never computed there) and xdot = xddot = accel = 0; Rp, omega and omegadot are as given.
PoseSample pose_from_rotation(double t, const Eigen::Matrix3d& Rp, const Eigen::Vector3d& omega,
                              const Eigen::Vector3d& omegadot);

/// A sample that a trajectory refuses: what() reads "invalid quaternion trajectory: sample K:
/// message"; sample() is K (0-based), message() the text after "sample K: ".
class TrajectorySampleError : public std::invalid_argument {
 public:
  TrajectorySampleError(std::size_t sample, const std::string& msg);
  std::size_t sample() const { return sample_; }
  const std::string& message() const { return msg_; }

 private:
  std::size_t sample_;
  std::string msg_;
};

/// Sampled unit quaternions q_k = (qw, qx, qy, qz) at strictly increasing times t_k, the
/// rotation from the platform frame to the base frame, Rp = R(q) (quaternion_rotation).
/// Interpolation on the unit sphere: the signs are aligned so that consecutive quaternions have
/// a non-negative dot product, each of the 4 components is splined by CubicSpline (not-a-knot),
/// and the curve is normalized, q(t) = p(t) / |p(t)|, with qdot and qddot from the quotient rule
/// (the exact derivatives of the normalized curve, which lies on the sphere and passes through
/// every sample). omega = 2 vec(qdot q^*) and omegadot = 2 vec(qddot q^*), in the base frame.
/// pose() takes Rp, omega and omegadot straight from q (no Euler singularity) and the Euler
/// angles and rates from pose_from_rotation; sample() then unwraps psi and delta across
/// samples (continue_angles), and keeps psi where the pose is upright (sin_phi = 0), so that
/// psi + delta (or psi - delta) carries the motion there.
class QuaternionTrajectory final : public Trajectory {
 public:
  /// Largest rotation between consecutive samples, rad, and the tolerance on |q_k| - 1
  /// (within it q_k is normalized).
  static constexpr double kMaxStepRad = 1.5707963267948966;
  static constexpr double kNormTol = 1e-3;
  /// Throws TrajectorySampleError (an std::invalid_argument) naming the first bad sample: fewer
  /// than 3 samples, sizes that differ, non-finite values, times not strictly increasing,
  /// ||q_k| - 1| > kNormTol, consecutive samples more than kMaxStepRad of rotation apart, or
  /// splines p(t) that stray from the sphere between two samples (|p| outside [0.5, 2] at one
  /// of 7 points between them: too uneven spacing; smooth motions stay within 0.1 of 1).
  QuaternionTrajectory(std::vector<double> t, std::array<std::vector<double>, 4> q);
  /// The interpolated unit quaternion (qw, qx, qy, qz) and its first and second derivatives.
  void evaluate_quaternion(double t, Eigen::Vector4d& q, Eigen::Vector4d& qdot,
                           Eigen::Vector4d& qddot) const;
  PoseSample pose(double t) const override;
  void continue_angles(const PoseSample& previous, PoseSample& s) const override;
  /// pose(t)'s x, xdot, xddot (angles not unwrapped; rates 0 where the pose is upright).
  void evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                Eigen::Vector3d& xddot) const override;
  double t_min() const override { return t0_; }
  double t_max() const override { return t1_; }

 private:
  double t0_ = 0, t1_ = 0;
  std::array<CubicSpline, 4> splines_;
};

/// Uniform sampling t_k = t_start + k dt, k = 0 .. size()-1, last sample <= t_end (to 1e-9 dt).
struct TimeGrid {
  double t_start = 0, t_end = 0, dt = 0.01;
  /// The most samples a grid may have, (t_end - t_start) / dt + 1.
  static constexpr std::size_t kMaxSamples = 10'000'000;
  /// Peaks, RMS values and the rate checks between samples need a path, not a pose.
  static constexpr std::size_t kMinSamples = 3;
  /// Every problem (fields t_start, t_end, dt): finite times, dt > 0, t_end > t_start, at most
  /// kMaxSamples and at least kMinSamples samples (dt not larger than the span). The relations
  /// are checked only when the three numbers are valid, and at most one of them is reported;
  /// messages name the other fields by their member names (see rename_fields).
  std::vector<FieldIssue> validate() const;
  std::size_t size() const;
  double time(std::size_t k) const { return t_start + static_cast<double>(k) * dt; }
};

/// Samples `traj` on `grid`. Throws std::invalid_argument if the grid is invalid or leaves the
/// trajectory's domain.
std::vector<PoseSample> sample(const Trajectory& traj, const TimeGrid& grid);

/// sample() a block at a time, in order, in memory of one block: next() fills `out` with the
/// next at most `count` samples, the same numbers sample() gives them (it continues the angles
/// across blocks). Throws as sample() does, on construction.
class GridSampler {
 public:
  GridSampler(const Trajectory& traj, const TimeGrid& grid);
  std::size_t size() const { return n_; }      ///< samples on the grid
  std::size_t position() const { return k_; }  ///< samples given so far
  /// The samples [position(), position() + count) clipped to size(); false when none are left.
  bool next(std::size_t count, std::vector<PoseSample>& out);

 private:
  const Trajectory& traj_;
  TimeGrid grid_;
  std::size_t n_ = 0, k_ = 0;
  PoseSample prev_;
};

}  // namespace spm
