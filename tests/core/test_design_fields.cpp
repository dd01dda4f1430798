// The design fields by index: design_member(p, k) is design_fields()[k]'s member, for a
// design of doubles and of the dual numbers that design gradients seed through it.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <utility>

#include "spm/gradient.hpp"
#include "spm/model.hpp"

namespace spm {
namespace {

/// Field k's value in the tests: distinct for every field.
double value_of(std::size_t k) { return 0.25 + 0.125 * static_cast<double>(k); }

TEST(DesignFields, DesignMemberIsTheFieldOfItsIndex) {
  // By name, written out here: the member each field name stands for.
  const std::pair<const char*, double DesignParams::*> by_name[] = {
      {"alpha1", &DesignParams::alpha1}, {"alpha2", &DesignParams::alpha2},
      {"beta", &DesignParams::beta},     {"gamma", &DesignParams::gamma},
      {"radius", &DesignParams::radius}, {"rho1", &DesignParams::rho1},
      {"rho2", &DesignParams::rho2},     {"rhoP", &DesignParams::rhoP}};
  const auto& fields = design_fields();
  ASSERT_EQ(fields.size(), std::size(by_name));
  ASSERT_EQ(kDesignMembers<double>.size(), fields.size());
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const DesignField& f = fields[k];
    const int index = static_cast<int>(k);
    EXPECT_STREQ(f.name, by_name[k].first);
    EXPECT_EQ(f.member, by_name[k].second) << f.name;
    EXPECT_EQ(find_design_field(by_name[k].second), &f) << f.name;
    // Set by index, read by name; set by name, read by index.
    DesignParams p;
    design_member(p, index) = value_of(k);
    EXPECT_EQ(p.*by_name[k].second, value_of(k)) << f.name;
    p.*by_name[k].second = -value_of(k);
    EXPECT_EQ(design_member(std::as_const(p), index), -value_of(k)) << f.name;
    // The only field out of range, named by validate() as the field of that name.
    const auto issues = validate(p);
    ASSERT_EQ(issues.size(), 1u) << f.name;
    EXPECT_EQ(issues[0].field, f.name);
  }
  DesignParams p;
  EXPECT_THROW(design_member(p, -1), std::out_of_range);
  EXPECT_THROW(design_member(p, static_cast<int>(fields.size())), std::out_of_range);
}

TEST(DesignFields, DesignMemberOfADualDesignIsTheSameField) {
  // One AD direction per design field.
  ASSERT_EQ(static_cast<std::size_t>(kMaxDesignDirections), design_fields().size());
  DesignParams p;
  for (std::size_t k = 0; k < design_fields().size(); ++k)
    p.*design_fields()[k].member = value_of(k);
  DesignParamsTpl<DesignDual> pd = p.cast<DesignDual>();
  for (std::size_t k = 0; k < design_fields().size(); ++k) {
    const int index = static_cast<int>(k);
    EXPECT_EQ(design_member(pd, index).v, value_of(k)) << design_fields()[k].name;
    design_member(pd, index) = DesignDual::variable(-value_of(k), index);
  }
  // Each seed went to its own member: the dual design's values and directions by field.
  const DesignParamsTpl<DesignDual>& c = pd;
  for (std::size_t k = 0; k < design_fields().size(); ++k) {
    const DesignDual& d = design_member(c, static_cast<int>(k));
    EXPECT_EQ(d.v, -value_of(k)) << design_fields()[k].name;
    for (std::size_t j = 0; j < design_fields().size(); ++j) EXPECT_EQ(d.d[j], j == k ? 1 : 0);
  }
  EXPECT_EQ(pd.alpha1.d[0], 1);
  EXPECT_EQ(pd.rhoP.d[7], 1);
  EXPECT_EQ(pd.gamma.v, -value_of(3));
}

}  // namespace
}  // namespace spm
