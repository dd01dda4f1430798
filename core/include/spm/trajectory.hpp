// Orientation trajectories in ZXZ Euler angles with exact first and second derivatives:
// the paper's harmonic form (section 4) and sampled angles through a not-a-knot cubic spline;
// uniform time grids and the design-independent pose samples (SPEC.md sections 2, 6, 7).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace spm {

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  /// Euler angles (psi, phi, delta), rad, and their first and second time derivatives.
  virtual void evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                        Eigen::Vector3d& xddot) const = 0;
  /// Domain of definition, s.
  virtual double t_min() const = 0;
  virtual double t_max() const = 0;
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

/// Uniform sampling t_k = t_start + k dt, k = 0 .. size()-1, last sample <= t_end (to 1e-9 dt).
struct TimeGrid {
  double t_start = 0, t_end = 0, dt = 0.01;
  static constexpr std::size_t kMaxSamples = 100'000'000;
  std::vector<std::string> validate() const;
  std::size_t size() const;
  double time(std::size_t k) const { return t_start + static_cast<double>(k) * dt; }
};

/// Everything about one instant that does not depend on the design, computed once.
struct PoseSample {
  double t = 0;
  Eigen::Vector3d x, xdot, xddot;  ///< Euler angles and derivatives
  Eigen::Matrix3d Rp;              ///< Rz(psi) Rx(phi) Rz(delta)
  Eigen::Vector3d omega;           ///< G_T xdot, rad/s
  Eigen::Vector3d omegadot;        ///< G_T xddot + Gdot_T xdot, rad/s^2
  Eigen::Vector3d accel;           ///< G_T xddot (the acceleration term's share of omegadot)
  double sin_phi = 0;
};

PoseSample make_pose_sample(double t, const Eigen::Vector3d& x, const Eigen::Vector3d& xdot,
                            const Eigen::Vector3d& xddot);

/// Samples `traj` on `grid`. Throws std::invalid_argument if the grid is invalid or leaves the
/// trajectory's domain.
std::vector<PoseSample> sample(const Trajectory& traj, const TimeGrid& grid);

}  // namespace spm
