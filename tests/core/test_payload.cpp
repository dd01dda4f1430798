// What the mechanism carries and drives (docs/CONVENTIONS.md section 8): a payload fixed to the
// platform and the actuators' reflected inertia, in both formulations of the inverse dynamics
// (section 5), in the energies, the split and the design gradients; and their validation.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <bit>
#include <cstdint>
#include <iostream>
#include <limits>
#include <string>

#include "../test_util.hpp"
#include "spm/ad.hpp"
#include "spm/dynamics.hpp"
#include "spm/euler.hpp"
#include "spm/lagrange.hpp"

namespace spm {
namespace {

// ---------------------------------------------------------------------------------------------
// The bare mechanism's torques as the library computed them before payload and actuator inertia
// existed (a copy of dynamics.hpp's formulas then, reading only the platform's own constants):
// the reference a design without payload must reproduce to the bit.
namespace before {
using V3 = Eigen::Vector3d;

V3 project(const Data& data, const V3& h_P, const std::array<V3, 3>& h_d, const V3& p) {
  V3 q = h_P;
  for (int i = 0; i < 3; ++i) q += h_d[i] - data.uxw[i] * (data.v[i].dot(h_d[i]) / data.Bdiag[i]);
  V3 tau;
  for (int i = 0; i < 3; ++i) tau[i] = data.Bdiag[i] * data.Ainv.col(i).dot(q) + p[i];
  return tau;
}

void gravity_moments(const Model& model, const Data& data, V3& h_P, std::array<V3, 3>& h_d, V3& p) {
  const V3 mg_P = model.platform_mass * model.gravity;
  const V3 mg_1 = model.proximal.mass * model.gravity;
  const V3 mg_2 = model.distal.mass * model.gravity;
  h_P = mg_P.cross(data.Rp * model.platform_com);
  for (int i = 0; i < 3; ++i) {
    h_d[i] = mg_2.cross(model.distal.com(data.w[i], data.n_dist[i]));
    p[i] = model.u[i].dot(mg_1.cross(model.proximal.com(model.u[i], data.n_prox[i])));
  }
}

V3 platform_gyroscopic(const Model& model, const Data& data) {
  const V3 Omega = data.Rp.transpose() * data.omega;
  const V3 IO = model.platform_inertia.cwiseProduct(Omega);
  return Omega.cross(IO);
}

V3 distal_rate(const Model& model, const Data& data, int i) {
  return data.thetadot[i] * model.u[i] + data.phi2dot[i] * data.w[i];
}

V3 distal_transport(const Data& data, int i) {
  return (data.phi2dot[i] * data.thetadot[i]) * data.uxw[i];
}

V3 inverse_dynamics(const Model& model, const Data& data) {
  V3 g_P, g_p;
  std::array<V3, 3> g_d;
  gravity_moments(model, data, g_P, g_d, g_p);
  const V3 Omegadot = data.Rp.transpose() * data.omegadot;
  const V3 h_P =
      data.Rp * (model.platform_inertia.cwiseProduct(Omegadot) + platform_gyroscopic(model, data)) +
      g_P;
  std::array<V3, 3> h_d;
  V3 p;
  const double J_uu = model.proximal.inertia_ee();
  for (int i = 0; i < 3; ++i) {
    const V3& u = model.u[i];
    const V3& w = data.w[i];
    const V3 om2 = distal_rate(model, data, i);
    const V3 om2dot = data.thetaddot[i] * u + data.phi2ddot[i] * w + distal_transport(data, i);
    const V3 I_om2 = model.distal.inertia_times(w, data.n_dist[i], om2);
    h_d[i] = model.distal.inertia_times(w, data.n_dist[i], om2dot) + om2.cross(I_om2) + g_d[i];
    p[i] = J_uu * data.thetaddot[i] + g_p[i];
  }
  return project(data, h_P, h_d, p);
}

void dynamics_split(const Model& model, const Data& data, const V3& accel, V3& tau_acc, V3& tau_vel,
                    V3& tau_grav) {
  std::array<V3, 3> h_d;
  V3 h_P, p;
  gravity_moments(model, data, h_P, h_d, p);
  tau_grav = project(data, h_P, h_d, p);
  const double J_uu = model.proximal.inertia_ee();
  h_P = data.Rp * model.platform_inertia.cwiseProduct(data.Rp.transpose() * accel);
  for (int i = 0; i < 3; ++i) {
    const double invB = 1.0 / data.Bdiag[i];
    const double th = data.A.row(i).dot(accel) * invB;
    const double ph2 = data.vxu[i].dot(accel) * invB;
    h_d[i] = model.distal.inertia_times(data.w[i], data.n_dist[i],
                                        V3(th * model.u[i] + ph2 * data.w[i]));
    p[i] = J_uu * th;
  }
  tau_acc = project(data, h_P, h_d, p);
  const V3 omegadot_vel = data.omegadot - accel;
  h_P = data.Rp * (model.platform_inertia.cwiseProduct(data.Rp.transpose() * omegadot_vel) +
                   platform_gyroscopic(model, data));
  for (int i = 0; i < 3; ++i) {
    const double invB = 1.0 / data.Bdiag[i];
    const V3& u = model.u[i];
    const V3& w = data.w[i];
    const V3 b =
        omegadot_vel - distal_transport(data, i) - data.phi3dot[i] * data.omega.cross(data.v[i]);
    const double th = data.A.row(i).dot(b) * invB;
    const double ph2 = data.vxu[i].dot(b) * invB;
    const V3 om2 = distal_rate(model, data, i);
    const V3 om2dot = th * u + ph2 * w + distal_transport(data, i);
    const V3 I_om2 = model.distal.inertia_times(w, data.n_dist[i], om2);
    h_d[i] = model.distal.inertia_times(w, data.n_dist[i], om2dot) + om2.cross(I_om2);
    p[i] = J_uu * th;
  }
  tau_vel = project(data, h_P, h_d, p);
}

double kinetic_energy(const Model& model, const Data& data) {
  const V3 Omega = data.Rp.transpose() * data.omega;
  double T = Omega.dot(model.platform_inertia.cwiseProduct(Omega));
  for (int i = 0; i < 3; ++i) {
    T += model.proximal.inertia_ee() * data.thetadot[i] * data.thetadot[i];
    const V3 om2 = data.thetadot[i] * model.u[i] + data.phi2dot[i] * data.w[i];
    T += om2.dot(model.distal.inertia_times(data.w[i], data.n_dist[i], om2));
  }
  return T / 2.0;
}

double potential_energy(const Model& model, const Data& data) {
  V3 mc = model.platform_mass * (data.Rp * model.platform_com);
  for (int i = 0; i < 3; ++i)
    mc += model.proximal.mass * model.proximal.com(model.u[i], data.n_prox[i]) +
          model.distal.mass * model.distal.com(data.w[i], data.n_dist[i]);
  return -model.gravity.dot(mc);
}
}  // namespace before

// ---------------------------------------------------------------------------------------------

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
::testing::AssertionResult same_bits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  for (int i = 0; i < 3; ++i)
    if (!same_bits(a[i], b[i]))
      return ::testing::AssertionFailure() << "entry " << i << ": " << format_number(a[i], 17)
                                           << " vs " << format_number(b[i], 17);
  return ::testing::AssertionSuccess();
}

/// A random rotation.
Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  return test::expmap(Eigen::Vector3d(test::uniform(rng, -3, 3), test::uniform(rng, -3, 3),
                                      test::uniform(rng, -3, 3)));
}

/// A random payload of about the mechanism's own size (so that it changes the torques by tens
/// of percent): the mass 0.2 to 2 times the moving mass, the centre of mass up to 0.8 R from O
/// in every direction, the inertia that of a solid ellipsoid of semi-axes up to 0.5 R (its
/// principal moments m/5 (b^2+c^2), ... obey the triangle inequality) in a random orientation.
void add_random_payload(std::mt19937_64& rng, DesignParams& p) {
  const Model bare(p);
  const double R = p.radius;
  p.payload_mass = test::uniform(rng, 0.2, 2.0) * bare.moving_mass;
  p.payload_com = Eigen::Vector3d(test::uniform(rng, -0.8, 0.8), test::uniform(rng, -0.8, 0.8),
                                  test::uniform(rng, -0.8, 0.8)) *
                  R;
  const double a = test::uniform(rng, 0.05, 0.5) * R, b = test::uniform(rng, 0.05, 0.5) * R,
               c = test::uniform(rng, 0.05, 0.5) * R;
  const Eigen::Vector3d l =
      p.payload_mass / 5 * Eigen::Vector3d(b * b + c * c, a * a + c * c, a * a + b * b);
  const Eigen::Matrix3d Q = random_rotation(rng);
  p.payload_inertia = Q * l.asDiagonal() * Q.transpose();
  // Symmetric to the bit, as a config would write it.
  p.payload_inertia = ((p.payload_inertia + p.payload_inertia.transpose()) / 2).eval();
}

/// Actuator inertias 0.1 to 3 times a proximal link's inertia about its axis, each its own.
void add_random_actuators(std::mt19937_64& rng, DesignParams& p) {
  const Model bare(p);
  for (double& a : p.actuator_inertia)
    a = test::uniform(rng, 0.1, 3.0) * bare.proximal.inertia_ee();
}

// As Dynamics.VirtualPowerEqualsLagrangeWithSplit: both sides are exact to rounding, the
// Lagrange side solves with J_x = J G_T, whose conditioning (|sin phi| >= 0.2, margins >= 0.1)
// costs a few digits; a payload up to twice the moving mass, off O by up to 0.8 R, changes the
// torques' size, not the conditioning: 1e-9 relative.
constexpr double kAgree = 1e-9;

TEST(Payload, VirtualPowerEqualsLagrange) {
  std::mt19937_64 rng(801);
  double worst = 0, worst_split = 0, worst_energy = 0;
  for (int n = 0; n < 60; ++n) {
    DesignParams p;
    Eigen::Vector3d x;
    test::random_design_and_pose(rng, p, x);
    add_random_payload(rng, p);
    add_random_actuators(rng, p);
    if (n % 4 == 1) p.payload_mass = 0;              // rotors alone (an inertia of its own left)
    if (n % 4 == 2) p.actuator_inertia = {0, 0, 0};  // payload alone
    const Model model(p);
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * 2, xdd = Eigen::Vector3d::Random() * 5;
    test::FullSample f(model);
    ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, xdd));
    const lagrange::Terms L = lagrange::terms(p, x, xd, xdd);
    ASSERT_TRUE(L.ok);
    const double e = test::rel_err(f.d.tau, L.tau);
    worst = std::max(worst, e);
    EXPECT_LT(e, kAgree) << "fast " << f.d.tau.transpose() << " lagrange " << L.tau.transpose();
    const double scale = L.tau_acc.norm() + L.tau_vel.norm() + L.tau_grav.norm();
    for (const auto& [a, b] : {std::pair{f.d.tau_acc, L.tau_acc}, std::pair{f.d.tau_vel, L.tau_vel},
                               std::pair{f.d.tau_grav, L.tau_grav}}) {
      const double es = (a - b).cwiseAbs().maxCoeff() / scale;
      worst_split = std::max(worst_split, es);
      EXPECT_LT(es, kAgree);
    }
    const double eT = std::abs(kinetic_energy(model, f.d) - L.T) / std::max(1.0, std::abs(L.T));
    const double eV = std::abs(potential_energy(model, f.d) - L.V) / std::max(1.0, std::abs(L.V));
    worst_energy = std::max({worst_energy, eT, eV});
    EXPECT_LT(eT, 1e-12);
    EXPECT_LT(eV, 1e-12);
    // The payload is not negligible: it moves the torques by more than a percent.
    if (p.payload_mass > 0) {
      DesignParams bare = p;
      bare.payload_mass = 0;
      bare.payload_inertia.setZero();
      const Model mb(bare);
      test::FullSample fb(mb);
      ASSERT_TRUE(test::evaluate_full(mb, fb, 0, x, xd, xdd));
      EXPECT_GT((fb.d.tau - f.d.tau).norm(), 1e-2 * f.d.tau.norm());
    }
  }
  std::cout << "worst relative difference with payload and rotors: total " << worst << ", split "
            << worst_split << ", energies " << worst_energy << "\n";
}

TEST(Payload, NoPayloadReproducesTheBareMechanismBitForBit) {
  // Zero payload and zero actuator inertia (the defaults, and the same set explicitly after a
  // payload was there): every added term is an exact zero.
  std::mt19937_64 rng(802);
  for (int n = 0; n < 40; ++n) {
    DesignParams p;
    Eigen::Vector3d x;
    test::random_design_and_pose(rng, p, x);
    if (n % 2) {  // zeros written over a payload (its centre of mass and inertia stay zero too)
      add_random_payload(rng, p);
      p.payload_mass = 0;
      p.payload_com.setZero();
      p.payload_inertia.setZero();
      p.actuator_inertia = {0, 0, 0};
    }
    const Model model(p);
    // The carried body is the platform, to the bit.
    const Eigen::Matrix3d diag = model.platform_inertia.asDiagonal();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) EXPECT_EQ(model.carried_inertia(r, c), diag(r, c)) << r << c;
    for (int r = 0; r < 3; ++r) EXPECT_TRUE(same_bits(model.carried_inertia(r, r), diag(r, r)));
    EXPECT_TRUE(same_bits(model.carried_mass, model.platform_mass));
    EXPECT_TRUE(same_bits(model.carried_com, model.platform_com));
    for (int i = 0; i < 3; ++i)
      EXPECT_TRUE(same_bits(model.proximal_axial_inertia[i], model.proximal.inertia_ee()));
    EXPECT_TRUE(same_bits(model.moving_mass,
                          3 * (model.proximal.mass + model.distal.mass) + model.platform_mass));
    for (const bool rest : {false, true}) {
      const Eigen::Vector3d xd =
          rest ? Eigen::Vector3d::Zero().eval() : Eigen::Vector3d(Eigen::Vector3d::Random() * 2);
      const Eigen::Vector3d xdd = Eigen::Vector3d::Random() * 5;
      test::FullSample f(model);
      ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, xdd));
      Eigen::Vector3d acc, vel, grav;
      before::dynamics_split(model, f.d, f.s.accel, acc, vel, grav);
      EXPECT_TRUE(same_bits(f.d.tau, before::inverse_dynamics(model, f.d))) << n;
      EXPECT_TRUE(same_bits(f.d.tau_acc, acc)) << n;
      EXPECT_TRUE(same_bits(f.d.tau_vel, vel)) << n;
      EXPECT_TRUE(same_bits(f.d.tau_grav, grav)) << n;
      EXPECT_TRUE(same_bits(kinetic_energy(model, f.d), before::kinetic_energy(model, f.d)));
      EXPECT_TRUE(same_bits(potential_energy(model, f.d), before::potential_energy(model, f.d)));
    }
  }
}

TEST(Payload, PointMassAtTheCentreChangesNoTorque) {
  // A point mass at O neither moves nor has a lever arm: m_L (|0|^2 I - 0 0^T) and m_L g x Rp 0
  // are exact zeros, so the torques, the split and the energies are the bare mechanism's to the
  // bit; only the moving mass grows.
  std::mt19937_64 rng(803);
  for (int n = 0; n < 40; ++n) {
    DesignParams p;
    Eigen::Vector3d x;
    test::random_design_and_pose(rng, p, x);
    const Model bare(p);
    p.payload_mass = test::uniform(rng, 0.1, 10.0) * bare.moving_mass;
    const Model model(p);
    EXPECT_NEAR(model.moving_mass, bare.moving_mass + p.payload_mass, 1e-14 * model.moving_mass);
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * 2, xdd = Eigen::Vector3d::Random() * 5;
    test::FullSample f(model), fb(bare);
    ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, xdd));
    ASSERT_TRUE(test::evaluate_full(bare, fb, 0, x, xd, xdd));
    EXPECT_TRUE(same_bits(f.d.tau, fb.d.tau)) << n;
    EXPECT_TRUE(same_bits(f.d.tau_acc, fb.d.tau_acc)) << n;
    EXPECT_TRUE(same_bits(f.d.tau_vel, fb.d.tau_vel)) << n;
    EXPECT_TRUE(same_bits(f.d.tau_grav, fb.d.tau_grav)) << n;
    EXPECT_TRUE(same_bits(kinetic_energy(model, f.d), kinetic_energy(bare, fb.d)));
    EXPECT_TRUE(same_bits(potential_energy(model, f.d), potential_energy(bare, fb.d)));
    // The Lagrange side merges the point mass into the platform (their common centre of mass):
    // the same to rounding.
    const lagrange::Terms L = lagrange::terms(p, x, xd, xdd);
    ASSERT_TRUE(L.ok);
    EXPECT_LT(test::rel_err(f.d.tau, L.tau), kAgree);
  }
}

TEST(Payload, PowerBalanceAlongTrajectory) {
  // tau . thetadot = d(T + V)/dt with the payload and the rotors, d/dt by a 4th-order central
  // difference (h = 1e-3: truncation ~ h^4 E''''' ~ 1e-12, rounding ~ 1e-16 E / h ~ 1e-13), as
  // Dynamics.PowerBalanceAlongTrajectory.
  std::mt19937_64 rng(804);
  const HarmonicTrajectory traj = HarmonicTrajectory::paper();
  int checked = 0;
  for (int n = 0; n < 10; ++n) {
    DesignParams p = test::random_design(rng);
    add_random_payload(rng, p);
    add_random_actuators(rng, p);
    const Model model(p);
    for (const auto& [P, dE] : test::power_balance(model, traj)) {
      EXPECT_NEAR(P, dE, 1e-8 * std::max(1.0, std::abs(P)));
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
}

TEST(Payload, PayloadTorquesAreNewtonEulerAboutTheFixedPoint) {
  // The payload is a rigid body turning about the fixed point O with the platform. By hand
  // (nothing from dynamics.hpp): its inertia about O in the base frame I_O = Rp (I_L + m_L
  // (|c_L|^2 I - c_L c_L^T)) Rp^T, its moment about O h_L = I_O omegadot + omega x I_O omega -
  // (Rp c_L) x m_L g, and by virtual power its torques J^T dtau = h_L: dtau = J^-T h_L. The
  // actuator inertia adds I_a,i thetaddot_i to joint i (d/dt of dT/dthetadot_i, T = I_a,i
  // thetadot_i^2 / 2). Each checked on its own against the mechanism without it.
  std::mt19937_64 rng(805);
  double worst_static = 0, worst_dynamic = 0, worst_rotor = 0;
  for (int n = 0; n < 40; ++n) {
    DesignParams p;
    Eigen::Vector3d x;
    test::random_design_and_pose(rng, p, x);
    const Model bare(p);
    add_random_payload(rng, p);
    const Model loaded(p);
    DesignParams q = bare.params();
    add_random_actuators(rng, q);
    const Model rotors(q);
    for (const bool at_rest : {true, false}) {
      const Eigen::Vector3d xd =
          at_rest ? Eigen::Vector3d::Zero().eval() : Eigen::Vector3d(Eigen::Vector3d::Random() * 2);
      const Eigen::Vector3d xdd =
          at_rest ? Eigen::Vector3d::Zero().eval() : Eigen::Vector3d(Eigen::Vector3d::Random() * 5);
      test::FullSample fb(bare), fl(loaded), fr(rotors);
      ASSERT_TRUE(test::evaluate_full(bare, fb, 0, x, xd, xdd));
      ASSERT_TRUE(test::evaluate_full(loaded, fl, 0, x, xd, xdd));
      ASSERT_TRUE(test::evaluate_full(rotors, fr, 0, x, xd, xdd));
      const Eigen::Matrix3d& Rp = fb.d.Rp;
      const Eigen::Vector3d& c = p.payload_com;
      const Eigen::Matrix3d IO =
          Rp *
          (p.payload_inertia +
           p.payload_mass * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose())) *
          Rp.transpose();
      const Eigen::Vector3d& om = fb.s.omega;
      const Eigen::Vector3d& omd = fb.s.omegadot;
      const Eigen::Vector3d h_L =
          IO * omd + om.cross(IO * om) - (Rp * c).cross(p.payload_mass * p.gravity);
      const Eigen::Vector3d dtau = fb.d.J.transpose().partialPivLu().solve(h_L);
      const double scale = fl.d.tau.norm() + fb.d.tau.norm();
      const double e = (fl.d.tau - fb.d.tau - dtau).norm() / scale;
      (at_rest ? worst_static : worst_dynamic) =
          std::max(at_rest ? worst_static : worst_dynamic, e);
      EXPECT_LT(e, 1e-12) << n;
      if (at_rest) {
        // Statics: all of it is gravity, and the virtual work of the payload's weight alone by
        // central differences of its potential -m_L g . (exp(r) Rp c_L) over small rotations.
        EXPECT_EQ(fl.d.tau_vel, Eigen::Vector3d::Zero());
        EXPECT_LT((fl.d.tau_grav - fl.d.tau).norm(), 1e-13 * fl.d.tau.norm());
        const double h = 1e-5;
        Eigen::Vector3d grad;
        for (int j = 0; j < 3; ++j) {
          auto V = [&](double s) {
            const Eigen::Vector3d r = Eigen::Vector3d::Unit(j) * s;
            return -p.payload_mass * p.gravity.dot(test::expmap(r) * Rp * c);
          };
          grad[j] = (V(h) - V(-h)) / (2 * h);
        }
        const Eigen::Vector3d JTdtau = fb.d.J.transpose() * (fl.d.tau - fb.d.tau);
        EXPECT_LT((JTdtau - grad).norm(), 1e-7 * std::max(1.0, grad.norm()));
        // The rotors have no static torque (thetaddot = 0 at rest): to the bit.
        EXPECT_TRUE(same_bits(fr.d.tau, fb.d.tau));
      } else {
        Eigen::Vector3d drot;
        for (int i = 0; i < 3; ++i) drot[i] = q.actuator_inertia[i] * fb.d.thetaddot[i];
        const double er = (fr.d.tau - fb.d.tau - drot).norm() / (fr.d.tau.norm() + fb.d.tau.norm());
        worst_rotor = std::max(worst_rotor, er);
        EXPECT_LT(er, 1e-13) << n;
      }
    }
  }
  std::cout << "payload by hand: static " << worst_static << ", dynamic " << worst_dynamic
            << "; rotors " << worst_rotor << " (relative)\n";
}

TEST(Payload, SplitTermsAddUpAndTheVelocityTermVanishesAtRest) {
  std::mt19937_64 rng(806);
  for (int n = 0; n < 40; ++n) {
    DesignParams p;
    Eigen::Vector3d x;
    test::random_design_and_pose(rng, p, x);
    add_random_payload(rng, p);
    add_random_actuators(rng, p);
    const Model model(p);
    for (const bool rest : {false, true}) {
      const Eigen::Vector3d xd =
          rest ? Eigen::Vector3d::Zero().eval() : Eigen::Vector3d(Eigen::Vector3d::Random() * 2);
      const Eigen::Vector3d xdd = Eigen::Vector3d::Random() * 5;
      test::FullSample f(model);
      ASSERT_TRUE(test::evaluate_full(model, f, 0, x, xd, xdd));
      const double scale =
          f.d.tau_acc.norm() + f.d.tau_vel.norm() + f.d.tau_grav.norm() + f.d.tau.norm();
      EXPECT_LT((f.d.tau_acc + f.d.tau_vel + f.d.tau_grav - f.d.tau).norm(), 1e-13 * scale);
      if (rest) {
        EXPECT_EQ(f.d.tau_vel, Eigen::Vector3d::Zero());
      }
    }
  }
}

TEST(Payload, DesignGradientsWithRespectToPayloadAndRotors) {
  // Forward-mode duals seeded on payload_mass and on the three actuator inertias together (one
  // direction, as the design key actuator_inertia_kg_m2 does) against central differences of
  // the double path. The torques are linear in both (the payload's weight and inertia about O
  // are m_L times fixed terms; the rotors add I_a thetaddot): a central difference of step
  // h = v0 / 2 is exact but for rounding, ~1e-16 |tau| / h.
  using D = ad::Dual<double, 2>;
  std::mt19937_64 rng(807);
  for (int n = 0; n < 20; ++n) {
    DesignParams p;
    Eigen::Vector3d x;
    test::random_design_and_pose(rng, p, x);
    add_random_payload(rng, p);
    add_random_actuators(rng, p);
    p.actuator_inertia = {p.actuator_inertia[0], p.actuator_inertia[0], p.actuator_inertia[0]};
    const Eigen::Vector3d xd = Eigen::Vector3d::Random() * 2, xdd = Eigen::Vector3d::Random() * 5;
    const PoseSample s = make_pose_sample(0, x, xd, xdd);
    DesignParamsTpl<D> pd = p.cast<D>();
    set_design_value(pd, 8, D::variable(p.payload_mass, 0));
    set_design_value(pd, kActuatorInertiaField, D::variable(p.actuator_inertia[0], 1));
    const ModelTpl<D> md(pd, true);
    DataTpl<D> dd(md);
    ASSERT_EQ(inverse_kinematics_axes(md, dd, s.Rp.cast<D>()), KinStatus::Ok);
    jacobian(md, dd);
    rates(md, dd, s.omega.cast<D>(), s.omegadot.cast<D>());
    inverse_dynamics(md, dd);
    EXPECT_EQ(md.moving_mass.d[0], 1);
    EXPECT_EQ(md.moving_mass.d[1], 0);
    auto tau_at = [&](int k, double v) {
      DesignParams q = p;
      set_design_value(q, k == 0 ? 8 : kActuatorInertiaField, v);
      const Model m(q);
      test::FullSample f(m);
      EXPECT_TRUE(test::evaluate_full(m, f, 0, x, xd, xdd));
      return f.d.tau;
    };
    for (int k = 0; k < 2; ++k) {
      const double v0 = k == 0 ? p.payload_mass : p.actuator_inertia[0];
      const double h = v0 / 2;
      const Eigen::Vector3d tp = tau_at(k, v0 + h), tm = tau_at(k, v0 - h);
      const Eigen::Vector3d fd = (tp - tm) / (2 * h);
      Eigen::Vector3d ad;
      for (int i = 0; i < 3; ++i) ad[i] = dd.tau[i].d[static_cast<std::size_t>(k)];
      const double tol = 1e-13 * (tp.norm() + tm.norm()) / h + 1e-12 * fd.norm();
      EXPECT_LT((ad - fd).norm(), tol)
          << n << " " << k << ": " << ad.transpose() << " vs " << fd.transpose();
      EXPECT_GT(ad.norm(), 0);
    }
  }
}

// --- validation ------------------------------------------------------------------------------

/// validate()'s issues of `p` with field `field`: exactly one, its message starting with `value`.
void expect_one_issue(const DesignParams& p, const std::string& field, const std::string& value,
                      const std::string& words = "") {
  const auto all = validate(p);
  const auto mine = issues_of(all, field);
  ASSERT_EQ(mine.size(), 1u) << field;
  EXPECT_EQ(all.size(), 1u) << field << ": " << all.back().str();
  EXPECT_EQ(mine[0].message.rfind(value, 0), 0u) << mine[0].message;
  if (!words.empty()) {
    EXPECT_NE(mine[0].message.find(words), std::string::npos) << mine[0].message;
  }
  try {
    const Model m(p);
    ADD_FAILURE() << field << " accepted";
  } catch (const DesignError& e) {
    ASSERT_FALSE(e.issues().empty());
    EXPECT_EQ(e.issues()[0].field, field);
  }
}

TEST(Payload, ValidationNamesEveryBadInput) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  {
    DesignParams p;
    p.payload_mass = -1;
    expect_one_issue(p, "payload_mass", "-1 is out of range", ">= 0 kg");
    ASSERT_TRUE(validate(p)[0].range.has_value());
    p.payload_mass = nan;
    expect_one_issue(p, "payload_mass", "nan");
    p.payload_mass = inf;
    expect_one_issue(p, "payload_mass", "inf");
  }
  {
    DesignParams p;
    p.payload_com[1] = inf;
    expect_one_issue(p, "payload_com[1]", "inf m must be finite");
    p.payload_com[1] = 0;
    p.payload_com[2] = -nan;
    expect_one_issue(p, "payload_com[2]", "-nan");
  }
  {
    DesignParams p;
    p.payload_inertia = Eigen::Matrix3d::Identity();
    p.payload_inertia(2, 0) = nan;
    expect_one_issue(p, "payload_inertia[2][0]", "nan kg m^2 must be finite");
  }
  {
    DesignParams p;  // not symmetric
    p.payload_inertia = Eigen::Matrix3d::Identity();
    p.payload_inertia(0, 1) = 0.2;
    p.payload_inertia(1, 0) = 0.1;
    expect_one_issue(p, "payload_inertia", "[[1, 0.2, 0], [0.1, 1, 0], [0, 0, 1]] kg m^2",
                     "not symmetric");
  }
  {
    DesignParams p;  // a negative principal moment (its diagonal positive)
    p.payload_inertia << 1, 2, 0, 2, 1, 0, 0, 0, 1;  // moments -1, 1, 3
    expect_one_issue(p, "payload_inertia", "[[1, 2, 0], [2, 1, 0], [0, 0, 1]] kg m^2",
                     "not positive semi-definite");
    p.payload_inertia = Eigen::Vector3d(-1e-3, 2, 2).asDiagonal();
    expect_one_issue(p, "payload_inertia", "[[-0.001,", "not positive semi-definite");
  }
  {
    DesignParams p;  // positive definite, but no rigid body has these moments
    p.payload_inertia = Eigen::Vector3d(1, 1, 3).asDiagonal();
    expect_one_issue(p, "payload_inertia", "[[1, 0, 0], [0, 1, 0], [0, 0, 3]] kg m^2",
                     "triangle inequality");
    // Rotated: the same moments.
    const Eigen::Matrix3d Q = test::expmap(Eigen::Vector3d(0.3, -0.5, 0.9));
    p.payload_inertia = Q * Eigen::Vector3d(1, 1.5, 2.6).asDiagonal() * Q.transpose();
    p.payload_inertia = ((p.payload_inertia + p.payload_inertia.transpose()) / 2).eval();
    expect_one_issue(p, "payload_inertia", "[[", "triangle inequality");
  }
  for (int i = 0; i < 3; ++i) {
    DesignParams p;
    p.actuator_inertia[static_cast<std::size_t>(i)] = -1e-4;
    expect_one_issue(p, "actuator_inertia[" + std::to_string(i) + "]", "-0.0001 is out of range",
                     ">= 0 kg m^2");
    p.actuator_inertia[static_cast<std::size_t>(i)] = inf;
    expect_one_issue(p, "actuator_inertia[" + std::to_string(i) + "]", "inf is out of range");
  }
  // Valid edge cases: nothing at all; a point mass; a thin rod (moments 0, I, I: the triangle
  // inequality with equality); a flat plate (I1 + I2 = I3); rounding-level asymmetry and negative
  // moments (below 1e-12 of the largest entry); zero-mass payload with inertia (a flywheel's
  // inertia without weight is allowed: nothing divides by it).
  {
    DesignParams p;
    EXPECT_TRUE(validate(p).empty());
    p.payload_mass = 3;
    p.payload_com = Eigen::Vector3d(0.1, 0, 0.2);
    EXPECT_TRUE(validate(p).empty());
    p.payload_inertia = Eigen::Vector3d(0, 2, 2).asDiagonal();
    EXPECT_TRUE(validate(p).empty());
    p.payload_inertia = Eigen::Vector3d(1, 2, 3).asDiagonal();
    EXPECT_TRUE(validate(p).empty());
    const Eigen::Matrix3d Q = test::expmap(Eigen::Vector3d(0.3, -0.5, 0.9));
    p.payload_inertia = Q * Eigen::Vector3d(0, 2, 2).asDiagonal() * Q.transpose();  // rounded
    const double l0 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(
                          (p.payload_inertia + p.payload_inertia.transpose()) / 2)
                          .eigenvalues()[0];
    EXPECT_LT(std::abs(l0), 1e-14);  // 0 to rounding, of either sign
    EXPECT_TRUE(validate(p).empty()) << validate(p)[0].str();
    p.payload_inertia(0, 0) -= 1e-13;  // a negative moment of -1e-13, 5e-14 of the largest entry
    EXPECT_TRUE(validate(p).empty()) << validate(p)[0].str();
    p.payload_inertia(0, 1) += 1e-13;  // 1e-13 asymmetry: below 1e-12 of 2
    EXPECT_TRUE(validate(p).empty());
    p.payload_inertia(0, 1) += 1e-11;
    EXPECT_EQ(issues_of(validate(p), "payload_inertia").size(), 1u);
    p.payload_mass = 0;
    p.payload_inertia = Eigen::Vector3d(1, 1, 1).asDiagonal();
    p.actuator_inertia = {0, 1e-3, 0};
    EXPECT_TRUE(validate(p).empty());
    EXPECT_NO_THROW(Model{p});
  }
  // Finite inputs whose products overflow.
  {
    DesignParams p;
    p.payload_mass = 1e300;
    p.payload_com = Eigen::Vector3d(1e10, 0, 0);
    EXPECT_TRUE(validate(p).empty());
    try {
      const Model m(p);
      ADD_FAILURE() << "overflow accepted";
    } catch (const DesignError& e) {
      EXPECT_TRUE(e.issues().empty());
      ASSERT_EQ(e.errors().size(), 1u);
      EXPECT_NE(e.errors()[0].find("overflow"), std::string::npos);
    }
  }
}

TEST(Payload, CarriedBodyConstants) {
  // The carried body: mass, centre of mass and inertia about O of platform and payload together,
  // against a direct sum of the two bodies' point-mass-and-inertia descriptions.
  std::mt19937_64 rng(808);
  for (int n = 0; n < 20; ++n) {
    DesignParams p = test::random_design(rng);
    add_random_payload(rng, p);
    add_random_actuators(rng, p);
    const Model m(p);
    const double mP = m.platform_mass, mL = p.payload_mass;
    EXPECT_NEAR(m.carried_mass, mP + mL, 1e-15 * (mP + mL));
    EXPECT_LT(test::rel_err(Eigen::Vector3d(m.carried_com * m.carried_mass),
                            Eigen::Vector3d(mP * m.platform_com + mL * p.payload_com)),
              1e-14);
    const Eigen::Vector3d& c = p.payload_com;
    Eigen::Matrix3d shift;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) shift(r, k) = (r == k ? c.dot(c) : 0) - c[r] * c[k];
    const Eigen::Matrix3d want =
        Eigen::Matrix3d(m.platform_inertia.asDiagonal()) + p.payload_inertia + mL * shift;
    EXPECT_LT(test::rel_err(m.carried_inertia, want), 1e-14);
    EXPECT_EQ(m.carried_inertia, m.carried_inertia.transpose());
    EXPECT_NEAR(m.moving_mass, 3 * (m.proximal.mass + m.distal.mass) + mP + mL,
                1e-14 * m.moving_mass);
    for (int i = 0; i < 3; ++i)
      EXPECT_EQ(m.proximal_axial_inertia[i], m.proximal.inertia_ee() + p.actuator_inertia[i]);
  }
}

}  // namespace
}  // namespace spm
