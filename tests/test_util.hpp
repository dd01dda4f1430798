// Shared test utilities: random designs and poses, Gauss-Legendre rules, rotations.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "spm/dynamics.hpp"
#include "spm/euler.hpp"
#include "spm/evaluate.hpp"
#include "spm/kinematics.hpp"
#include "spm/metric_table.hpp"
#include "spm/model.hpp"
#include "spm/trajectory.hpp"

namespace spm::test {

constexpr double kDeg = std::numbers::pi / 180.0;

inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

/// Every trajectory metric the metric table names, by name: its scalars, and each joint of its
/// vectors ("name[i]"). Tests that compare two evaluations compare all of them, so a metric added
/// to the table is compared too.
inline std::vector<std::pair<std::string, double>> metric_values(const Metrics& m) {
  std::vector<std::pair<std::string, double>> out;
  for (const MetricDef& d : metric_table()) {
    if (d.field) out.emplace_back(std::string(d.name), m.*(d.field));
    if (d.vec)
      for (int i = 0; i < 3; ++i)
        out.emplace_back(std::string(d.name) + "[" + std::to_string(i) + "]", (m.*(d.vec))[i]);
  }
  return out;
}

/// A random design away from the edges of the ranges.
inline DesignParams random_design(std::mt19937_64& rng) {
  DesignParams p;
  p.alpha1 = uniform(rng, 50, 130) * kDeg;
  p.alpha2 = uniform(rng, 50, 130) * kDeg;
  p.beta = uniform(rng, 25, 80) * kDeg;
  p.gamma = uniform(rng, 20, 70) * kDeg;
  p.radius = uniform(rng, 0.3, 2.0);
  p.rho1 = uniform(rng, 0.5, 3.0);
  p.rho2 = uniform(rng, 0.5, 3.0);
  p.rhoP = uniform(rng, 0.5, 3000.0);
  p.gravity = Eigen::Vector3d(uniform(rng, -3, 3), uniform(rng, -3, 3), uniform(rng, -10, -8));
  for (int i = 0; i < 3; ++i) p.mode[i] = rng() % 2 ? 1 : -1;
  return p;
}

/// Euler angles with |sin phi| >= 0.2 where the model's IK succeeds with margins >= 0.1.
/// Returns false after `tries` failures.
inline bool random_feasible_pose(const Model& model, std::mt19937_64& rng, Eigen::Vector3d& x,
                                 int tries = 2000) {
  Data data(model);
  for (int k = 0; k < tries; ++k) {
    const double psi = uniform(rng, -std::numbers::pi, std::numbers::pi);
    const double phi = (rng() % 2 ? 1 : -1) * uniform(rng, 0.2, 0.9);
    const double delta = -psi + uniform(rng, -0.6, 0.6);
    x = Eigen::Vector3d(psi, phi, delta);
    if (inverse_kinematics(model, data, rotation_zxz(psi, phi, delta)) != KinStatus::Ok) continue;
    jacobian(model, data);
    if (data.serial_measure.minCoeff() > 0.1 && data.parallel_measure > 0.1) return true;
  }
  return false;
}

/// A random design together with a feasible pose of it (designs without one are redrawn).
inline void random_design_and_pose(std::mt19937_64& rng, DesignParams& p, Eigen::Vector3d& x) {
  for (;;) {
    p = random_design(rng);
    if (random_feasible_pose(Model(p), rng, x, 500)) return;
  }
}

/// A random regular case: a design and a pose of it where the IK succeeds with margins >= 0.1,
/// the model, and its data after inverse_kinematics at the pose and (when that succeeded, as it
/// did for random_feasible_pose) jacobian.
struct RegularCase {
  RegularCase(const DesignParams& design, const Eigen::Vector3d& angles)
      : p(design),
        x(angles),
        Rp(rotation_zxz(x[0], x[1], x[2])),
        model(p),
        d(model),
        ik(inverse_kinematics(model, d, Rp)) {
    if (ik == KinStatus::Ok) jacobian(model, d);
  }
  DesignParams p;
  Eigen::Vector3d x;   ///< ZXZ Euler angles of the pose, rad
  Eigen::Matrix3d Rp;  ///< rotation_zxz(x)
  Model model;
  Data d;
  KinStatus ik;  ///< what inverse_kinematics returned
};

/// The case of random_design_and_pose's draw (the same draws from rng, the same design and pose).
inline RegularCase random_regular_case(std::mt19937_64& rng) {
  DesignParams p;
  Eigen::Vector3d x;
  random_design_and_pose(rng, p, x);
  return RegularCase(p, x);
}

/// Gauss-Legendre nodes and weights on [a, b].
inline void gauss_legendre(int n, double a, double b, std::vector<double>& x,
                           std::vector<double>& w) {
  x.assign(n, 0);
  w.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), dp = 0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) p0 = 1;
      dp = n * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    x[i] = 0.5 * (a + b) + 0.5 * (b - a) * z;
    w[i] = (b - a) / ((1 - z * z) * dp * dp);
  }
}

/// Rotation exp(h * axis^) (axis need not be unit).
inline Eigen::Matrix3d expmap(const Eigen::Vector3d& r) {
  const double a = r.norm();
  if (a == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, r / a).toRotationMatrix();
}

/// Relative error |a - b|_inf / max(|b|_inf, floor).
template <class A, class B>
double rel_err(const A& a, const B& b, double floor = 1e-300) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), floor);
}

/// One sample through the whole fast path: the pose at (t, x, xd, xdd), inverse kinematics,
/// Jacobian, condition number, rates, inverse dynamics and the split. False without an IK root.
struct FullSample {
  Data d;
  PoseSample s;
  explicit FullSample(const Model& m) : d(m) {}
};
inline bool evaluate_full(const Model& model, FullSample& f, double t, const Eigen::Vector3d& x,
                          const Eigen::Vector3d& xd, const Eigen::Vector3d& xdd) {
  f.s = make_pose_sample(t, x, xd, xdd);
  if (inverse_kinematics(model, f.d, f.s.Rp) != KinStatus::Ok) return false;
  jacobian(model, f.d);
  condition_number(model, f.d);
  rates(model, f.d, f.s.omega, f.s.omegadot);
  inverse_dynamics(model, f.d);
  dynamics_split(model, f.d, f.s.accel);
  return true;
}

/// The power balance along `traj`: at t = 0.2, 0.57, ... < 6.4 s, the actuators' power
/// tau . thetadot and d(T + V)/dt by a fourth-order central difference (h = 1 ms), at the instants
/// where both are finite and the serial and parallel margins are >= 0.3 (away from singularities,
/// where the energy's higher derivatives stay moderate). Pairs (power, dE/dt).
inline std::vector<std::pair<double, double>> power_balance(const Model& model,
                                                            const Trajectory& traj) {
  FullSample f(model);
  auto energy = [&](double t, double* power) {
    Eigen::Vector3d x, xd, xdd;
    traj.evaluate(t, x, xd, xdd);
    if (!evaluate_full(model, f, t, x, xd, xdd)) return std::numeric_limits<double>::quiet_NaN();
    if (power) *power = f.d.tau.dot(f.d.thetadot);
    return kinetic_energy(model, f.d) + potential_energy(model, f.d);
  };
  std::vector<std::pair<double, double>> out;
  for (double t = 0.2; t < 6.4; t += 0.37) {
    double P = 0;
    const double E0 = energy(t, &P);
    const double sm = f.d.serial_measure.minCoeff(), pm = f.d.parallel_measure;
    const double h = 1e-3;
    const double dE = (-energy(t + 2 * h, nullptr) + 8 * energy(t + h, nullptr) -
                       8 * energy(t - h, nullptr) + energy(t - 2 * h, nullptr)) /
                      (12 * h);
    if (!std::isfinite(E0) || !std::isfinite(dE)) continue;
    if (sm < 0.3 || pm < 0.3) continue;
    out.emplace_back(P, dE);
  }
  return out;
}

}  // namespace spm::test
