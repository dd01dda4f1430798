#include "spm/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "spm/euler.hpp"

namespace spm {
namespace {
const char* kAngleNames[3] = {"psi", "phi", "delta"};

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

[[noreturn]] void fail(const std::vector<std::string>& errors, const char* what) {
  std::string s = what;
  for (std::size_t k = 0; k < errors.size(); ++k) s += (k ? "; " : ": ") + errors[k];
  throw std::invalid_argument(s);
}
}  // namespace

HarmonicTrajectory::HarmonicTrajectory(std::array<HarmonicAngle, 3> angles)
    : angles_(std::move(angles)) {
  std::vector<std::string> errors;
  for (int a = 0; a < 3; ++a) {
    const auto& ang = angles_[a];
    if (!std::isfinite(ang.offset))
      errors.push_back(std::string(kAngleNames[a]) + ".offset = " + num(ang.offset) +
                       " must be finite");
    for (std::size_t k = 0; k < ang.terms.size(); ++k) {
      const auto& term = ang.terms[k];
      const std::string where = std::string(kAngleNames[a]) + ".terms[" + std::to_string(k) + "]";
      if (!std::isfinite(term.amplitude))
        errors.push_back(where + ".amplitude = " + num(term.amplitude) + " must be finite");
      if (!std::isfinite(term.omega))
        errors.push_back(where + ".omega = " + num(term.omega) + " must be finite");
      if (!std::isfinite(term.phase))
        errors.push_back(where + ".phase = " + num(term.phase) + " must be finite");
    }
  }
  if (!errors.empty()) fail(errors, "invalid harmonic trajectory");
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
        errors.push_back("sample " + std::to_string(k) + ": t = " + num(t[k]) + " is not finite");
      else if (k > 0 && !(t[k] > t[k - 1]))
        errors.push_back("sample " + std::to_string(k) + ": t = " + num(t[k]) +
                         " is not greater than the previous t = " + num(t[k - 1]));
      for (int a = 0; a < 3; ++a)
        if (!std::isfinite(x[a][k]))
          errors.push_back("sample " + std::to_string(k) + ": " + kAngleNames[a] + " = " +
                           num(x[a][k]) + " is not finite");
    }
  }
  if (!errors.empty()) fail(errors, "invalid sampled trajectory");
  t0_ = t.front();
  t1_ = t.back();
  for (int a = 0; a < 3; ++a) splines_[a] = CubicSpline(t, std::move(x[a]));
}

void SplineTrajectory::evaluate(double t, Eigen::Vector3d& x, Eigen::Vector3d& xdot,
                                Eigen::Vector3d& xddot) const {
  for (int a = 0; a < 3; ++a) splines_[a].evaluate(t, x[a], xdot[a], xddot[a]);
}

std::vector<std::string> TimeGrid::validate() const {
  std::vector<std::string> errors;
  if (!std::isfinite(t_start)) errors.push_back("t_start = " + num(t_start) + " s must be finite");
  if (!std::isfinite(t_end)) errors.push_back("t_end = " + num(t_end) + " s must be finite");
  if (!(dt > 0 && std::isfinite(dt))) errors.push_back("dt = " + num(dt) + " s must be positive");
  if (errors.empty() && !(t_end >= t_start))
    errors.push_back("t_end = " + num(t_end) + " s is before t_start = " + num(t_start) + " s");
  if (errors.empty() && (t_end - t_start) / dt + 1 > static_cast<double>(kMaxSamples))
    errors.push_back("(t_end - t_start)/dt + 1 = " + num((t_end - t_start) / dt + 1) +
                     " samples exceeds the limit of " + std::to_string(kMaxSamples));
  return errors;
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

std::vector<PoseSample> sample(const Trajectory& traj, const TimeGrid& grid) {
  const auto errors = grid.validate();
  if (!errors.empty()) fail(errors, "invalid time grid");
  const std::size_t n = grid.size();
  const double t_last = grid.time(n - 1);
  const double slack = 1e-9 * grid.dt;
  if (grid.t_start < traj.t_min() - slack || t_last > traj.t_max() + slack)
    throw std::invalid_argument("time grid [" + num(grid.t_start) + ", " + num(t_last) +
                                "] s leaves the trajectory's domain [" + num(traj.t_min()) + ", " +
                                num(traj.t_max()) + "] s");
  std::vector<PoseSample> out;
  out.reserve(n);
  Eigen::Vector3d x, xd, xdd;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = std::clamp(grid.time(k), traj.t_min(), traj.t_max());
    traj.evaluate(t, x, xd, xdd);
    out.push_back(make_pose_sample(grid.time(k), x, xd, xdd));
  }
  return out;
}

}  // namespace spm
