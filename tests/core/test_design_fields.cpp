// The design fields by index: design_value(p, k) and set_design_value(p, k, v) read and set
// design_fields()[k], a scalar member or (actuator_inertia) all three entries, for a design of
// doubles and of the dual numbers that design gradients seed through them.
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

/// The entries of field k, by name (written out here): the members each field name stands for.
std::vector<double*> entries_of(DesignParams& p, const std::string& name) {
  if (name == "alpha1") return {&p.alpha1};
  if (name == "alpha2") return {&p.alpha2};
  if (name == "beta") return {&p.beta};
  if (name == "gamma") return {&p.gamma};
  if (name == "radius") return {&p.radius};
  if (name == "rho1") return {&p.rho1};
  if (name == "rho2") return {&p.rho2};
  if (name == "rhoP") return {&p.rhoP};
  if (name == "payload_mass") return {&p.payload_mass};
  if (name == "actuator_inertia")
    return {&p.actuator_inertia[0], &p.actuator_inertia[1], &p.actuator_inertia[2]};
  return {};
}

TEST(DesignFields, DesignValueIsTheFieldOfItsIndex) {
  const char* names[] = {"alpha1", "alpha2", "beta", "gamma",        "radius",
                         "rho1",   "rho2",   "rhoP", "payload_mass", "actuator_inertia"};
  const std::pair<const char*, double DesignParams::*> members[] = {
      {"alpha1", &DesignParams::alpha1},
      {"alpha2", &DesignParams::alpha2},
      {"beta", &DesignParams::beta},
      {"gamma", &DesignParams::gamma},
      {"radius", &DesignParams::radius},
      {"rho1", &DesignParams::rho1},
      {"rho2", &DesignParams::rho2},
      {"rhoP", &DesignParams::rhoP},
      {"payload_mass", &DesignParams::payload_mass}};
  const auto& fields = design_fields();
  ASSERT_EQ(fields.size(), std::size(names));
  ASSERT_EQ(fields.size(), static_cast<std::size_t>(kDesignFieldCount));
  ASSERT_EQ(kDesignMembers<double>.size(), std::size(members));
  EXPECT_STREQ(fields[kActuatorInertiaField].name, "actuator_inertia");
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const DesignField& f = fields[k];
    const int index = static_cast<int>(k);
    EXPECT_STREQ(f.name, names[k]);
    EXPECT_EQ(find_design_field(std::string(names[k])), &f) << f.name;
    if (k < std::size(members)) {
      EXPECT_EQ(f.member, members[k].second) << f.name;
      EXPECT_EQ(find_design_field(members[k].second), &f) << f.name;
      EXPECT_EQ(f.entries, 1);
    } else {
      EXPECT_EQ(f.member, nullptr) << f.name;
      EXPECT_EQ(f.entries, 3);
    }
    // Set by index, read by name; set by name, read by index.
    DesignParams p;
    const auto at = entries_of(p, f.name);
    ASSERT_EQ(at.size(), static_cast<std::size_t>(f.entries)) << f.name;
    set_design_value(p, index, value_of(k));
    for (double* e : at) EXPECT_EQ(*e, value_of(k)) << f.name;
    for (double* e : at) *e = -value_of(k);
    EXPECT_EQ(design_value(std::as_const(p), index), -value_of(k)) << f.name;
    // The only field out of range (every entry of an array field), named by validate() as the
    // field of that name, each entry "name[i]".
    const auto issues = validate(p);
    ASSERT_EQ(issues.size(), at.size()) << f.name;
    for (std::size_t i = 0; i < at.size(); ++i) {
      const std::string want = f.entries == 1 ? std::string(f.name)
                                              : std::string(f.name) + "[" + std::to_string(i) + "]";
      EXPECT_EQ(issues[i].field, want);
      ASSERT_TRUE(issues[i].range.has_value());
      EXPECT_EQ(issues[i].range->lo, f.range.lo);
      EXPECT_EQ(issues[i].message.rfind(format_number(-value_of(k)), 0), 0u) << issues[i].message;
    }
  }
  // The actuator field reads joint 0; the others may differ (set one by one in a config).
  DesignParams p;
  p.actuator_inertia = {1.0, 2.0, 3.0};
  EXPECT_EQ(design_value(p, kActuatorInertiaField), 1.0);
  // payload_mass and actuator_inertia are >= 0: 0 is valid.
  EXPECT_FALSE(fields[8].range.open_lo);
  EXPECT_FALSE(fields[kActuatorInertiaField].range.open_lo);
  EXPECT_TRUE(fields[8].range.contains(0));
  EXPECT_FALSE(fields[8].range.contains(-1e-300));
  EXPECT_THROW(design_value(p, -1), std::out_of_range);
  EXPECT_THROW(design_value(p, kDesignFieldCount), std::out_of_range);
  EXPECT_THROW(set_design_value(p, kDesignFieldCount, 1.0), std::out_of_range);
  EXPECT_EQ(find_design_field(static_cast<double DesignParams::*>(nullptr)), nullptr);
  EXPECT_EQ(find_design_field(std::string("actuator_inertia[0]")), nullptr);
}

TEST(DesignFields, DesignValueOfADualDesignIsTheSameField) {
  // At most kMaxDesignDirections fields are seeded at once: every window of 8 consecutive fields.
  ASSERT_LE(static_cast<std::size_t>(kMaxDesignDirections), design_fields().size());
  const std::size_t nf = design_fields().size(), nd = kMaxDesignDirections;
  for (std::size_t first = 0; first + nd <= nf; ++first) {
    DesignParams p;
    for (std::size_t k = 0; k < nf; ++k) set_design_value(p, static_cast<int>(k), value_of(k));
    DesignParamsTpl<DesignDual> pd = p.cast<DesignDual>();
    for (std::size_t j = 0; j < nd; ++j) {
      const std::size_t k = first + j;
      const int index = static_cast<int>(k);
      EXPECT_EQ(design_value(pd, index).v, value_of(k)) << design_fields()[k].name;
      set_design_value(pd, index, DesignDual::variable(-value_of(k), static_cast<int>(j)));
    }
    // Each seed went to its own field (every entry of an array field): the dual design's values
    // and directions by field.
    const DesignParamsTpl<DesignDual>& c = pd;
    for (std::size_t k = 0; k < nf; ++k) {
      const DesignDual d = design_value(c, static_cast<int>(k));
      const bool seeded = k >= first && k < first + nd;
      EXPECT_EQ(d.v, seeded ? -value_of(k) : value_of(k)) << design_fields()[k].name;
      for (std::size_t j = 0; j < nd; ++j)
        EXPECT_EQ(d.d[j], seeded && j == k - first ? 1 : 0) << design_fields()[k].name;
    }
    if (first + nd > static_cast<std::size_t>(kActuatorInertiaField))
      for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(pd.actuator_inertia[i].v, -value_of(kActuatorInertiaField));
        EXPECT_EQ(pd.actuator_inertia[i].d[kActuatorInertiaField - first], 1);
      }
  }
  DesignParamsTpl<DesignDual> pd;
  set_design_value(pd, 0, DesignDual::variable(1.0, 0));
  set_design_value(pd, 7, DesignDual::variable(2.0, 7));
  EXPECT_EQ(pd.alpha1.d[0], 1);
  EXPECT_EQ(pd.rhoP.d[7], 1);
}

}  // namespace
}  // namespace spm
