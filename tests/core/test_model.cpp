#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "../test_util.hpp"
#include "spm/model.hpp"

namespace spm {
namespace {

bool mentions(const std::vector<FieldIssue>& errors, const std::string& what) {
  for (const auto& e : errors)
    if (e.str().find(what) != std::string::npos) return true;
  return false;
}

TEST(Model, ValidDesignHasNoErrors) { EXPECT_TRUE(validate(DesignParams{}).empty()); }

TEST(Model, RejectsEachBadParameterByName) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  DesignParams p;
  p.alpha1 = 0;
  p.alpha2 = std::numbers::pi;
  p.beta = -0.1;
  p.gamma = std::numbers::pi / 2;
  p.radius = 0;
  p.rho1 = -1;
  p.rho2 = nan;
  p.rhoP = 0;
  p.gravity[1] = std::numeric_limits<double>::infinity();
  p.mode = {1, 0, 2};
  const auto errors = validate(p);
  for (const char* name : {"alpha1", "alpha2", "beta", "gamma", "radius", "rho1", "rho2", "rhoP",
                           "gravity[1]", "mode[1]", "mode[2]"})
    EXPECT_TRUE(mentions(errors, name)) << name;
  EXPECT_FALSE(mentions(errors, "mode[0]"));
  EXPECT_EQ(errors.size(), 11u);
  try {
    Model m(p);
    FAIL() << "Model accepted an invalid design";
  } catch (const DesignError& e) {
    EXPECT_EQ(e.errors().size(), 11u);
    EXPECT_NE(std::string(e.what()).find("alpha1"), std::string::npos);
  }
}

TEST(Model, OpenRangesAreOpen) {
  DesignParams p;
  p.gamma = std::nextafter(std::numbers::pi / 2, 0.0);
  EXPECT_TRUE(validate(p).empty());
  p.alpha1 = std::nextafter(0.0, 1.0);
  EXPECT_TRUE(validate(p).empty());
}

TEST(Model, AxesAreUnitAndReferenceFramesOrthonormal) {
  std::mt19937_64 rng(3);
  for (int n = 0; n < 20; ++n) {
    auto p = test::random_design(rng);
    for (auto& xi : p.theta_reference) xi = test::uniform(rng, -3, 3);
    const Model m(p);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(m.u[i].norm(), 1, 1e-15);
      EXPECT_NEAR(m.v0[i].norm(), 1, 1e-15);
      EXPECT_NEAR(m.x[i].norm(), 1, 1e-15);
      EXPECT_NEAR(m.x[i].dot(m.u[i]), 0, 1e-15);
      EXPECT_NEAR(m.y[i].dot(m.u[i]), 0, 1e-15);
      EXPECT_NEAR(std::acos(-m.u[i].z()), p.beta, 1e-14);
      EXPECT_NEAR(std::acos(m.v0[i].z()), p.gamma, 1e-14);
    }
  }
}

}  // namespace
}  // namespace spm
