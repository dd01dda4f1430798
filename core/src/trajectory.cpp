#include "spm/trajectory.hpp"
#include "spm/validation.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "spm/euler.hpp"

namespace spm {
namespace {
const char* kAngleNames[3] = {"psi", "phi", "delta"};

}  // namespace

HarmonicTrajectory::HarmonicTrajectory(std::array<HarmonicAngle, 3> angles)
    : angles_(std::move(angles)) {
  std::vector<std::string> errors;
  for (int a = 0; a < 3; ++a) {
    const auto& ang = angles_[a];
    if (!std::isfinite(ang.offset))
      errors.push_back(std::string(kAngleNames[a]) + ".offset = " + format_number(ang.offset) +
                       " must be finite");
    for (std::size_t k = 0; k < ang.terms.size(); ++k) {
      const auto& term = ang.terms[k];
      const std::string where = std::string(kAngleNames[a]) + ".terms[" + std::to_string(k) + "]";
      if (!std::isfinite(term.amplitude))
        errors.push_back(where + ".amplitude = " + format_number(term.amplitude) +
                         " must be finite");
      if (!std::isfinite(term.omega))
        errors.push_back(where + ".omega = " + format_number(term.omega) + " must be finite");
      if (!std::isfinite(term.phase))
        errors.push_back(where + ".phase = " + format_number(term.phase) + " must be finite");
    }
  }
  throw_if_invalid(errors, "harmonic trajectory");
}

HarmonicTrajectory HarmonicTrajectory::paper() {
  using Fn = HarmonicTerm::Fn;
  return HarmonicTrajectory({HarmonicAngle{0.0, {{Fn::Sin, 0.56, 1.2, -59.9}}},
                             HarmonicAngle{0.0, {{Fn::Cos, -0.4, 0.4, -20.0}}},
                             HarmonicAngle{0.0, {{Fn::Sin, -0.36, 0.6, -30.0}}}});
}

void HarmonicTrajectory::evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                                  Eigen::Vector3d& xddot) const {
  for (int a = 0; a < 3; ++a) {
    double p = angles_[a].offset, dp = 0, ddp = 0;
    for (const auto& term : angles_[a].terms) {
      const double arg = term.omega * t + term.phase;
      const double s = std::sin(arg), c = std::cos(arg);
      const double w = term.omega, A = term.amplitude;
      if (term.fn == HarmonicTerm::Fn::Sin) {
        p += A * s;
        dp += A * w * c;
        ddp -= A * w * w * s;
      } else {
        p += A * c;
        dp -= A * w * s;
        ddp -= A * w * w * c;
      }
    }
    x[a] = p;
    xdot[a] = dp;
    xddot[a] = ddp;
  }
}

double HarmonicTrajectory::t_min() const { return -std::numeric_limits<double>::infinity(); }
double HarmonicTrajectory::t_max() const { return std::numeric_limits<double>::infinity(); }

CubicSpline::CubicSpline(std::vector<double> t, std::vector<double> y)
    : t_(std::move(t)), y_(std::move(y)), m_(t_.size(), 0.0) {
  const std::size_t n = t_.size();
  if (n < 2 || y_.size() != n)
    throw std::invalid_argument("CubicSpline: need >= 2 matching points");
  if (n == 2) return;  // a line: zero curvature
  std::vector<double> h(n - 1), d(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    h[k] = t_[k + 1] - t_[k];
    d[k] = (y_[k + 1] - y_[k]) / h[k];
  }
  if (n == 3) {  // one parabola
    const double c = 2.0 * (d[1] - d[0]) / (h[0] + h[1]);
    std::fill(m_.begin(), m_.end(), c);
    return;
  }
  // Unknowns m_1 .. m_{n-2}; rows i = 1 .. n-2:
  //   h_{i-1} m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_i m_{i+1} = 6 (d_i - d_{i-1}),
  // with not-a-knot ends m_0 = ((h0+h1) m_1 - h0 m_2)/h1 and the mirror at the right.
  const std::size_t N = n - 2;
  std::vector<double> lo(N, 0.0), di(N, 0.0), up(N, 0.0), rhs(N, 0.0);
  for (std::size_t r = 0; r < N; ++r) {
    const std::size_t i = r + 1;
    lo[r] = h[i - 1];
    di[r] = 2.0 * (h[i - 1] + h[i]);
    up[r] = h[i];
    rhs[r] = 6.0 * (d[i] - d[i - 1]);
  }
  di[0] += h[0] * (h[0] + h[1]) / h[1];
  up[0] -= h[0] * h[0] / h[1];
  const double ha = h[n - 3], hb = h[n - 2];
  di[N - 1] += hb * (ha + hb) / ha;
  lo[N - 1] -= hb * hb / ha;
  // Thomas algorithm
  for (std::size_t r = 1; r < N; ++r) {
    const double f = lo[r] / di[r - 1];
    di[r] -= f * up[r - 1];
    rhs[r] -= f * rhs[r - 1];
  }
  m_[N] = rhs[N - 1] / di[N - 1];
  for (std::size_t r = N - 1; r-- > 0;) m_[r + 1] = (rhs[r] - up[r] * m_[r + 2]) / di[r];
  m_[0] = ((h[0] + h[1]) * m_[1] - h[0] * m_[2]) / h[1];
  m_[n - 1] = ((ha + hb) * m_[n - 2] - hb * m_[n - 3]) / ha;
}

void CubicSpline::evaluate(double t, double& y, double& dy, double& ddy) const {
  const std::size_t n = t_.size();
  std::size_t k = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin());
  k = std::clamp<std::size_t>(k, 1, n - 1) - 1;
  const double h = t_[k + 1] - t_[k];
  const double a = t_[k + 1] - t, b = t - t_[k];
  const double m0 = m_[k], m1 = m_[k + 1];
  const double c0 = y_[k] / h - m0 * h / 6.0, c1 = y_[k + 1] / h - m1 * h / 6.0;
  y = m0 * a * a * a / (6.0 * h) + m1 * b * b * b / (6.0 * h) + c0 * a + c1 * b;
  dy = -m0 * a * a / (2.0 * h) + m1 * b * b / (2.0 * h) - c0 + c1;
  ddy = (m0 * a + m1 * b) / h;
}

SplineTrajectory::SplineTrajectory(std::vector<double> t, std::array<std::vector<double>, 3> x) {
  std::vector<std::string> errors;
  if (t.size() < 2) errors.push_back("need at least 2 samples, got " + std::to_string(t.size()));
  for (int a = 0; a < 3; ++a)
    if (x[a].size() != t.size())
      errors.push_back(std::string(kAngleNames[a]) + " has " + std::to_string(x[a].size()) +
                       " samples, t has " + std::to_string(t.size()));
  if (errors.empty()) {
    for (std::size_t k = 0; k < t.size(); ++k) {
      if (!std::isfinite(t[k]))
        errors.push_back("sample " + std::to_string(k) + ": t = " + format_number(t[k]) +
                         " is not finite");
      else if (k > 0 && !(t[k] > t[k - 1]))
        errors.push_back("sample " + std::to_string(k) + ": t = " + format_number(t[k]) +
                         " is not greater than the previous t = " + format_number(t[k - 1]));
      for (int a = 0; a < 3; ++a)
        if (!std::isfinite(x[a][k]))
          errors.push_back("sample " + std::to_string(k) + ": " + kAngleNames[a] + " = " +
                           format_number(x[a][k]) + " is not finite");
    }
  }
  throw_if_invalid(errors, "sampled trajectory");
  t0_ = t.front();
  t1_ = t.back();
  for (int a = 0; a < 3; ++a) splines_[a] = CubicSpline(t, std::move(x[a]));
}

void SplineTrajectory::evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                                Eigen::Vector3d& xddot) const {
  for (int a = 0; a < 3; ++a) splines_[a].evaluate(t, x[a], xdot[a], xddot[a]);
}

Eigen::Matrix3d quaternion_rotation(const Eigen::Vector4d& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Eigen::Matrix3d R;
  R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return R;
}

Eigen::Vector3d zxz_angles(const Eigen::Matrix3d& R, double upright_sin_phi) {
  const double sin_phi = std::hypot(R(0, 2), R(1, 2));
  const double phi = std::atan2(sin_phi, R(2, 2));  // well conditioned also near 0 and pi
  if (!(sin_phi >= upright_sin_phi)) return {std::atan2(R(1, 0), R(0, 0)), phi, 0.0};
  return {std::atan2(R(0, 2), -R(1, 2)), phi, std::atan2(R(2, 0), R(2, 1))};
}

PoseSample pose_from_rotation(double t, const Eigen::Matrix3d& Rp, const Eigen::Vector3d& omega,
                              const Eigen::Vector3d& omegadot) {
  PoseSample s;
  s.t = t;
  s.Rp = Rp;
  s.omega = omega;
  s.omegadot = omegadot;
  s.x = zxz_angles(Rp, kUprightSinPhi);
  const double sin_phi = std::hypot(Rp(0, 2), Rp(1, 2));
  if (!(sin_phi >= kUprightSinPhi)) {  // upright: the Euler rates are undefined
    s.sin_phi = 0;
    s.xdot.setZero();
    s.xddot.setZero();
    s.accel.setZero();
    return s;
  }
  s.sin_phi = sin_phi;
  const double c = std::cos(s.x[0]), sn = std::sin(s.x[0]), cf = std::cos(s.x[1]);
  // G_T^-1 in closed form (det G_T = -sin(phi)):
  //   phidot = c w1 + s w2, deltadot = (s w1 - c w2) / sin(phi), psidot = w3 - cos(phi) deltadot.
  auto solve = [&](const Eigen::Vector3d& w) {
    const double dd = (sn * w[0] - c * w[1]) / sin_phi;
    return Eigen::Vector3d(w[2] - cf * dd, c * w[0] + sn * w[1], dd);
  };
  s.xdot = solve(omega);
  s.accel = omegadot - G_T_dot(s.x[0], s.x[1], s.xdot[0], s.xdot[1]) * s.xdot;
  s.xddot = solve(s.accel);
  return s;
}

TrajectorySampleError::TrajectorySampleError(std::size_t sample, const std::string& msg)
    : std::invalid_argument("invalid quaternion trajectory: sample " + std::to_string(sample) +
                            ": " + msg),
      sample_(sample),
      msg_(msg) {}

QuaternionTrajectory::QuaternionTrajectory(std::vector<double> t,
                                           std::array<std::vector<double>, 4> q) {
  const std::size_t n = t.size();
  if (n < 3) throw TrajectorySampleError(n, "need at least 3 samples, got " + std::to_string(n));
  const char* names[4] = {"qw", "qx", "qy", "qz"};
  for (int c = 0; c < 4; ++c)
    if (q[c].size() != n)
      throw TrajectorySampleError(std::min(n, q[c].size()),
                                  std::string(names[c]) + " has " + std::to_string(q[c].size()) +
                                      " samples, t has " + std::to_string(n));
  const double cos_half_max = std::cos(0.5 * kMaxStepRad);
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(t[k]))
      throw TrajectorySampleError(k, "t = " + format_number(t[k]) + " is not finite");
    if (k > 0 && !(t[k] > t[k - 1]))
      throw TrajectorySampleError(
          k, "t = " + format_number(t[k]) +
                 " is not greater than the previous t = " + format_number(t[k - 1]));
    Eigen::Vector4d v;
    for (int c = 0; c < 4; ++c) {
      v[c] = q[c][k];
      if (!std::isfinite(v[c]))
        throw TrajectorySampleError(
            k, std::string(names[c]) + " = " + format_number(v[c]) + " is not finite");
    }
    const double norm = v.norm();
    if (!(std::abs(norm - 1) <= kNormTol))
      throw TrajectorySampleError(k, "|q| = " + format_number(norm, 9) +
                                         " differs from 1 by more than " + format_number(kNormTol) +
                                         " (not a unit quaternion)");
    v /= norm;
    if (k > 0) {
      Eigen::Vector4d prev;
      for (int c = 0; c < 4; ++c) prev[c] = q[c][k - 1];
      double dot = prev.dot(v);
      if (dot < 0) {  // q and -q are the same rotation: take the one nearer the previous sample
        v = -v;
        dot = -dot;
      }
      if (dot < cos_half_max - 1e-12) {  // 1e-12: exactly 90 deg passes despite rounding
        const double deg = 2 * std::acos(std::min(dot, 1.0)) * 180 / std::numbers::pi;
        throw TrajectorySampleError(k, "the rotation from the previous sample is " +
                                           format_number(deg, 6) + " deg, more than " +
                                           format_number(kMaxStepRad * 180 / std::numbers::pi, 6) +
                                           " deg (sample the motion more finely)");
      }
    }
    for (int c = 0; c < 4; ++c) q[c][k] = v[c];
  }
  t0_ = t.front();
  t1_ = t.back();
  for (int c = 0; c < 4; ++c) splines_[c] = CubicSpline(t, q[c]);
  // |p(t)| stays near 1 for samples of a smooth motion (within 0.1 for steps of 90 deg). A
  // spline that strays far from the sphere between two samples (very uneven spacing) does not
  // interpolate the motion, and near the origin q(t) would be meaningless.
  constexpr int kChecks = 8;
  constexpr double kMinNorm = 0.5, kMaxNorm = 2.0;
  for (std::size_t k = 0; k + 1 < n; ++k)
    for (int j = 1; j < kChecks; ++j) {
      const double tt = t[k] + (t[k + 1] - t[k]) * j / kChecks;
      Eigen::Vector4d p;
      for (int c = 0; c < 4; ++c) {
        double d, dd;
        splines_[c].evaluate(tt, p[c], d, dd);
      }
      if (!(p.norm() >= kMinNorm && p.norm() <= kMaxNorm))
        throw TrajectorySampleError(
            k + 1, "between this sample and the previous one (t = " + format_number(t[k]) + " .. " +
                       format_number(t[k + 1]) +
                       " s) the spline of the quaternions strays from the unit " +
                       "sphere (|p| = " + format_number(p.norm(), 3) +
                       "): the samples are too unevenly spaced for the motion");
    }
}

void QuaternionTrajectory::evaluate_quaternion(double t, Eigen::Vector4d& q, Eigen::Vector4d& qdot,
                                               Eigen::Vector4d& qddot) const {
  Eigen::Vector4d p, pd, pdd;
  for (int c = 0; c < 4; ++c) splines_[c].evaluate(t, p[c], pd[c], pdd[c]);
  // q = p / n, n = |p|: n ndot = p.pd, n nddot = pd.pd + p.pdd - ndot^2, and from q n = p,
  // qdot n + q ndot = pd, qddot n + 2 qdot ndot + q nddot = pdd.
  const double n = p.norm();
  q = p / n;
  const double ndot = q.dot(pd);
  const double nddot = (pd.squaredNorm() + p.dot(pdd) - ndot * ndot) / n;
  qdot = (pd - q * ndot) / n;
  qddot = (pdd - 2 * ndot * qdot - nddot * q) / n;
}

PoseSample QuaternionTrajectory::pose(double t) const {
  Eigen::Vector4d q, qd, qdd;
  evaluate_quaternion(t, q, qd, qdd);
  // Rp = R(q) gives qdot = omega q / 2 (omega in the base frame as a pure quaternion), so
  // omega = 2 vec(qdot q^*) = 2 (w vdot - wdot v + v x vdot); differentiating,
  // omegadot = 2 vec(qddot q^*) (the vector part of qdot qdot^* is 0).
  const double w = q[0];
  const Eigen::Vector3d v = q.tail<3>(), vd = qd.tail<3>(), vdd = qdd.tail<3>();
  const Eigen::Vector3d omega = 2 * (w * vd - qd[0] * v + v.cross(vd));
  const Eigen::Vector3d omegadot = 2 * (w * vdd - qdd[0] * v + v.cross(vdd));
  return pose_from_rotation(t, quaternion_rotation(q), omega, omegadot);
}

void QuaternionTrajectory::continue_angles(const PoseSample& previous, PoseSample& s) const {
  constexpr double kTwoPi = 2 * std::numbers::pi;
  auto unwrap = [&](double a, double ref) { return a + kTwoPi * std::round((ref - a) / kTwoPi); };
  if (s.sin_phi == 0) {
    // Upright: x = (psi + delta or psi - delta, phi, 0); keep the previous psi, move delta.
    const double sum = s.x[0];
    s.x[0] = previous.x[0];
    s.x[2] = unwrap(std::cos(s.x[1]) > 0 ? sum - s.x[0] : s.x[0] - sum, previous.x[2]);
  } else {
    s.x[0] = unwrap(s.x[0], previous.x[0]);
    s.x[2] = unwrap(s.x[2], previous.x[2]);
  }
}

void QuaternionTrajectory::evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                                    Eigen::Vector3d& xddot) const {
  const PoseSample s = pose(t);
  x = s.x;
  xdot = s.xdot;
  xddot = s.xddot;
}

std::vector<FieldIssue> TimeGrid::validate() const {
  std::vector<FieldIssue> e;
  if (!std::isfinite(t_start))
    e.push_back({"t_start", format_number(t_start) + " s must be finite"});
  if (!std::isfinite(t_end)) e.push_back({"t_end", format_number(t_end) + " s must be finite"});
  constexpr ValueRange positive{0, std::numeric_limits<double>::infinity(), true, false};
  if (!positive.contains(dt))
    e.push_back({"dt", out_of_range_message(format_number(dt), positive, "s"), positive});
  if (!e.empty()) return e;
  if (!(t_end > t_start))
    return {{"t_end",
             format_number(t_end) + " must be greater than t_start = " + format_number(t_start)}};
  const double n = (t_end - t_start) / dt + 1;
  if (n > static_cast<double>(kMaxSamples))
    return {{"dt", format_number(dt) + " s gives " + format_number(std::floor(n)) +
                       " samples over [t_start, t_end]; the limit is " +
                       std::to_string(kMaxSamples)}};
  if (dt > t_end - t_start)
    return {{"dt", format_number(dt) + " s is larger than the span [" + format_number(t_start) +
                       ", " + format_number(t_end) + "] s: the trajectory would be one sample"}};
  if (size() < kMinSamples)
    return {{"dt", format_number(dt) + " s gives " + std::to_string(size()) + " samples over [" +
                       format_number(t_start) + ", " + format_number(t_end) + "] s; at least " +
                       std::to_string(kMinSamples) +
                       " are needed (peaks, RMS and the rate checks need a path)"}};
  return e;
}

std::size_t TimeGrid::size() const {
  return static_cast<std::size_t>(std::floor((t_end - t_start) / dt + 1e-9)) + 1;
}

PoseSample make_pose_sample(double t, const Eigen::Vector3d& x, const Eigen::Vector3d& xdot,
                            const Eigen::Vector3d& xddot) {
  PoseSample s;
  s.t = t;
  s.x = x;
  s.xdot = xdot;
  s.xddot = xddot;
  s.Rp = rotation_zxz(x[0], x[1], x[2]);
  const Eigen::Matrix3d G = G_T(x[0], x[1]);
  s.omega = G * xdot;
  s.accel = G * xddot;
  s.omegadot = s.accel + G_T_dot(x[0], x[1], xdot[0], xdot[1]) * xdot;
  s.sin_phi = std::sin(x[1]);
  return s;
}

PoseSample Trajectory::pose(double t) const {
  Eigen::Vector3d x, xd, xdd;
  evaluate(t, x, xd, xdd);
  return make_pose_sample(t, x, xd, xdd);
}

namespace {
/// Throws unless `grid` is valid and lies in the trajectory's domain.
void check_grid(const Trajectory& traj, const TimeGrid& grid) {
  throw_if_invalid(grid.validate(), "time grid");
  const std::size_t n = grid.size();
  const double t_last = grid.time(n - 1);
  const double slack = 1e-9 * grid.dt;
  if (grid.t_start < traj.t_min() - slack || t_last > traj.t_max() + slack)
    throw std::invalid_argument("time grid [" + format_number(grid.t_start) + ", " +
                                format_number(t_last) + "] s leaves the trajectory's domain [" +
                                format_number(traj.t_min()) + ", " + format_number(traj.t_max()) +
                                "] s");
}

/// Sample k of the grid (the angles continued from `prev` when k > 0).
PoseSample grid_sample(const Trajectory& traj, const TimeGrid& grid, std::size_t k,
                       const PoseSample& prev) {
  PoseSample s = traj.pose(std::clamp(grid.time(k), traj.t_min(), traj.t_max()));
  s.t = grid.time(k);
  if (k > 0) traj.continue_angles(prev, s);
  return s;
}
}  // namespace

std::vector<PoseSample> sample(const Trajectory& traj, const TimeGrid& grid) {
  check_grid(traj, grid);
  const std::size_t n = grid.size();
  std::vector<PoseSample> out;
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k)
    out.push_back(grid_sample(traj, grid, k, k > 0 ? out.back() : PoseSample{}));
  return out;
}

GridSampler::GridSampler(const Trajectory& traj, const TimeGrid& grid) : traj_(traj), grid_(grid) {
  check_grid(traj, grid);
  n_ = grid.size();
}

bool GridSampler::next(std::size_t count, std::vector<PoseSample>& out) {
  out.clear();
  const std::size_t end = std::min(n_, k_ + count);
  for (; k_ < end; ++k_) {
    prev_ = grid_sample(traj_, grid_, k_, prev_);
    out.push_back(prev_);
  }
  return !out.empty();
}

}  // namespace spm
