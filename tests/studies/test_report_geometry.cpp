// What the reports draw, checked against the model: the payload's box in the mechanism drawing
// has the payload's centre and, with the payload's mass spread uniformly, its inertia.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "spm/paper.hpp"
#include "spm/studies/report.hpp"

namespace spm::test {
namespace {

/// The inertia about its centre of a uniform box of mass m given by its twelve edges (three
/// orthogonal side vectors s_k from any corner): m/12 sum_k (|s_k|^2 I - s_k s_k^T).
struct Box {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
};
Box box_of(const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& edges, double m) {
  Box b;
  const Eigen::Vector3d c0 = edges.front().first;
  std::vector<Eigen::Vector3d> sides;
  for (const auto& [p, q] : edges) {
    b.centre += (p + q) / 24;  // each corner ends three edges: 12 edges, 24 ends, 8 corners
    if (p == c0) sides.push_back(q - p);
    if (q == c0) sides.push_back(p - q);
  }
  EXPECT_EQ(sides.size(), 3u);
  for (const Eigen::Vector3d& s : sides)
    b.inertia += m / 12 * (s.squaredNorm() * Eigen::Matrix3d::Identity() - s * s.transpose());
  return b;
}

TEST(ReportGeometry, PayloadBoxHasThePayloadsCentreAndInertia) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.1, 1.0), c(-0.05, 0.05);
  for (int trial = 0; trial < 50; ++trial) {
    DesignParams p = paper_design();
    p.payload_mass = 0.5 * u(rng);
    // A valid inertia: principal moments of a random box (triangle inequality holds), turned.
    const Eigen::Vector3d s(u(rng), u(rng), trial % 10 == 0 ? 0.0 : u(rng));  // a plate too
    const Eigen::Vector3d I = p.payload_mass / 12 *
                              Eigen::Vector3d(s[1] * s[1] + s[2] * s[2], s[0] * s[0] + s[2] * s[2],
                                              s[0] * s[0] + s[1] * s[1]);
    const Eigen::Matrix3d Q = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    p.payload_inertia = Q * I.asDiagonal() * Q.transpose();
    p.payload_com = Eigen::Vector3d(c(rng), c(rng), c(rng));
    const Eigen::Matrix3d Rp = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    const auto edges = studies::payload_box_edges(p, Rp);
    ASSERT_EQ(edges.size(), 12u);
    const Box b = box_of(edges, p.payload_mass);
    // Rounding of an eigen-decomposition and square roots: 1e-12 of the largest moment.
    const Eigen::Matrix3d want = Rp * p.payload_inertia * Rp.transpose();
    EXPECT_LT((b.inertia - want).norm(), 1e-12 * want.norm()) << trial;
    EXPECT_LT((b.centre - Rp * p.payload_com).norm(), 1e-14) << trial;  // sums of 24 ends
  }
  // No payload, or a point mass: nothing to draw as a body.
  DesignParams p = paper_design();
  EXPECT_TRUE(studies::payload_box_edges(p, Eigen::Matrix3d::Identity()).empty());
  p.payload_mass = 0.3;
  p.payload_com = Eigen::Vector3d(0, 0, 0.02);
  EXPECT_TRUE(studies::payload_box_edges(p, Eigen::Matrix3d::Identity()).empty());
}

}  // namespace
}  // namespace spm::test
