// The closed-form mass model (docs/CONVENTIONS.md section 4) against numerical integration.
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "spm/model.hpp"

namespace spm {
namespace {

struct Moments {
  double mass = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();  // integral of p dm
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
};

// Arc of radius R from e towards n, angle a, linear density rho: 200-point Gauss-Legendre.
Moments integrate_arc(double rho, double R, double a, const Eigen::Vector3d& e,
                      const Eigen::Vector3d& n) {
  std::vector<double> s, w;
  test::gauss_legendre(200, 0, a, s, w);
  Moments m;
  for (std::size_t k = 0; k < s.size(); ++k) {
    const Eigen::Vector3d p = R * (std::cos(s[k]) * e + std::sin(s[k]) * n);
    const double dm = rho * R * w[k];
    m.mass += dm;
    m.first += dm * p;
    m.inertia += dm * (p.squaredNorm() * Eigen::Matrix3d::Identity() - p * p.transpose());
  }
  return m;
}

// Solid tetrahedron O, P1, P2, P3 as p = r q(s, t), q = P1 + s (P2-P1) + s t (P3-P2),
// dV = r^2 |q . (q_s x q_t)| dr ds dt, tensor Gauss-Legendre (exact: polynomial integrand).
Moments integrate_pyramid(double rho, const Eigen::Vector3d& P1, const Eigen::Vector3d& P2,
                          const Eigen::Vector3d& P3) {
  std::vector<double> x, w;
  test::gauss_legendre(8, 0, 1, x, w);
  Moments m;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = 0; j < x.size(); ++j)
      for (std::size_t k = 0; k < x.size(); ++k) {
        const double r = x[i], s = x[j], t = x[k];
        const Eigen::Vector3d q = P1 + s * (P2 - P1) + s * t * (P3 - P2);
        const Eigen::Vector3d qs = (P2 - P1) + t * (P3 - P2), qt = s * (P3 - P2);
        const double dm = rho * w[i] * w[j] * w[k] * r * r * std::abs(q.dot(qs.cross(qt)));
        const Eigen::Vector3d p = r * q;
        m.mass += dm;
        m.first += dm * p;
        m.inertia += dm * (p.squaredNorm() * Eigen::Matrix3d::Identity() - p * p.transpose());
      }
  return m;
}

// Relative tolerance: both sides are accurate to rounding (the quadratures are exact or
// spectrally convergent), so 1e-12 leaves room only for accumulation error.
constexpr double kTol = 1e-12;

TEST(MassModel, ArcsMatchNumericalIntegration) {
  std::mt19937_64 rng(11);
  for (double a : {0.3, 1.0, std::numbers::pi / 2, 2.0, 3.0}) {
    for (double R : {0.25, 1.0, 1.7}) {
      const double rho = test::uniform(rng, 0.5, 4.0);
      const ArcTpl<double> arc = ArcTpl<double>::make(rho, R, a);
      // A random in-plane frame.
      const Eigen::Matrix3d Q = test::expmap(Eigen::Vector3d::Random() * 2);
      const Eigen::Vector3d e = Q.col(0), n = Q.col(1);
      const Moments ref = integrate_arc(rho, R, a, e, n);
      EXPECT_NEAR(arc.mass, ref.mass, kTol * ref.mass);
      EXPECT_LT(test::rel_err(arc.com(e, n) * arc.mass, ref.first), kTol)
          << "a=" << a << " R=" << R;
      EXPECT_LT(test::rel_err(arc.inertia(e, n), ref.inertia), kTol) << "a=" << a << " R=" << R;
      const Eigen::Vector3d x = Eigen::Vector3d::Random();
      EXPECT_LT(test::rel_err(arc.inertia_times(e, n, x), Eigen::Vector3d(ref.inertia * x)), kTol);
      // Paper eq. (6) with R = 1: inertia about e is rho/2 (a - sin(2a)/2) R^3.
      EXPECT_NEAR(arc.inertia_ee(), rho / 2 * (a - std::sin(2 * a) / 2) * R * R * R,
                  kTol * arc.inertia_ee());
    }
  }
}

TEST(MassModel, PyramidMatchesNumericalIntegration) {
  for (double gamma_deg : {10.0, 30.0, 45.0, 60.0, 80.0}) {
    for (double R : {0.5, 1.0, 2.0}) {
      DesignParams p;
      p.gamma = gamma_deg * test::kDeg;
      p.radius = R;
      p.rhoP = 7.5;
      const Model m(p);
      const Moments ref = integrate_pyramid(p.rhoP, R * m.v0[0], R * m.v0[1], R * m.v0[2]);
      EXPECT_NEAR(m.platform_mass, ref.mass, kTol * ref.mass) << gamma_deg;
      EXPECT_LT(test::rel_err(Eigen::Vector3d(m.platform_com * m.platform_mass), ref.first), kTol);
      const Eigen::Matrix3d I = m.platform_inertia.asDiagonal();
      EXPECT_LT(test::rel_err(I, ref.inertia), kTol) << "gamma=" << gamma_deg << " R=" << R;
    }
  }
}

TEST(MassModel, MovingMassSumsTheBodies) {
  DesignParams p;
  p.rho1 = 2;
  p.rho2 = 3;
  p.rhoP = 5;
  p.radius = 0.5;
  const Model m(p);
  const double links = 3 * (2 * 0.5 * p.alpha1 + 3 * 0.5 * p.alpha2);
  const double plat =
      5 * 0.125 * std::sqrt(3.0) / 4 * std::pow(std::sin(p.gamma), 2) * std::cos(p.gamma);
  EXPECT_NEAR(m.moving_mass, links + plat, 1e-14);
}

}  // namespace
}  // namespace spm
