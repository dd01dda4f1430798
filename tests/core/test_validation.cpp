// The library's validation rules (spm/validation.hpp): field issues with their ranges, numbers
// as a config writes them, and each struct's validate() — TimeGrid, WorkspaceRegion and
// spm::validate(DesignParams) — naming its fields, entry points refusing what it refuses.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "spm/model.hpp"
#include "spm/trajectory.hpp"
#include "spm/validation.hpp"
#include "spm/workspace.hpp"

namespace spm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Validation, NumbersAsAConfigWritesThem) {
  EXPECT_EQ(format_number(0.015), "0.015");  // not 0.014999999999999999
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(1e200), "1e+200");
  EXPECT_EQ(format_number(-1), "-1");
  EXPECT_EQ(format_number(0.1 + 0.2), "0.30000000000000004");  // still reads back exactly
  EXPECT_EQ(format_number(kInf), "inf");
  EXPECT_EQ(format_number(1.0 / 3.0, 6), "0.333333");
  for (double v : {std::numbers::pi, 1e-300, 123456.789, 2.0 / 3.0})
    EXPECT_EQ(std::stod(format_number(v)), v);
}

TEST(Validation, RangesAndTheirMessages) {
  const ValueRange open{0, 1, true, true};
  EXPECT_FALSE(open.contains(0));
  EXPECT_TRUE(open.contains(0.5));
  EXPECT_FALSE(open.contains(std::nan("")));
  EXPECT_EQ(open.str(), "(0, 1)");
  EXPECT_EQ((ValueRange{0, kInf, true, false}).str(), "> 0");
  EXPECT_EQ((ValueRange{-kInf, 5, false, false}).str(), "<= 5");
  EXPECT_FALSE((ValueRange{0, kInf, true, false}).contains(kInf));  // finite only
  const ValueRange pi{0, std::numbers::pi, false, false, "[0, pi]"};
  EXPECT_EQ(pi.str(), "[0, pi]");
  EXPECT_EQ(pi.in_unit(std::numbers::pi / 180).str(), "[0, 180]");
  EXPECT_EQ(out_of_range_message("200", pi.in_unit(std::numbers::pi / 180), "deg"),
            "200 is out of range: expected a finite number [0, 180] deg");
  EXPECT_EQ(out_of_range_message("2", ValueRange{0, 1}),
            "2 is out of range: expected a finite number [0, 1]");
}

TEST(Validation, RenameFieldsRenamesWholeWordsOnly) {
  const std::vector<std::pair<std::string, std::string>> names = {{"t_start", "t_start_s"},
                                                                  {"dt", "dt_s"}};
  EXPECT_EQ(rename_fields("over [t_start, t_end]; dt, width", names),
            "over [t_start_s, t_end]; dt_s, width");
  EXPECT_EQ(rename_fields("t_start_s and xdt stay", names), "t_start_s and xdt stay");
}

TEST(Validation, TimeGridNamesEachFieldAndOwnsTheSampleLimit) {
  EXPECT_TRUE((TimeGrid{0, 6.5, 0.01}).validate().empty());
  const auto bad = TimeGrid{std::nan(""), kInf, -1}.validate();
  ASSERT_EQ(bad.size(), 3u);  // every field, no relation
  EXPECT_EQ(bad[0].field, "t_start");
  EXPECT_EQ(bad[1].field, "t_end");
  EXPECT_EQ(bad[2].field, "dt");
  ASSERT_TRUE(bad[2].range.has_value());
  EXPECT_EQ(bad[2].message, "-1 is out of range: expected a finite number > 0 s");
  // One relation at a time, on the field to change.
  const auto order = TimeGrid{1, 1, 0.1}.validate();
  ASSERT_EQ(order.size(), 1u);
  EXPECT_EQ(order[0].str(), "t_end: 1 must be greater than t_start = 1");
  EXPECT_EQ(TimeGrid::kMaxSamples, 10'000'000u);
  const double last_ok = static_cast<double>(TimeGrid::kMaxSamples - 1);
  EXPECT_TRUE((TimeGrid{0, last_ok, 1}).validate().empty());
  const auto many = TimeGrid{0, last_ok + 1, 1}.validate();
  ASSERT_EQ(many.size(), 1u);
  EXPECT_EQ(many[0].str(),
            "dt: 1 s gives 10000001 samples over [t_start, t_end]; the limit is 10000000");
  const auto two = TimeGrid{0, 0.015, 0.01}.validate();
  ASSERT_EQ(two.size(), 1u);
  EXPECT_EQ(two[0].message.rfind("0.01 s gives 2 samples over [0, 0.015] s; at least 3", 0), 0u);
  // sample() refuses what validate() refuses, in its words.
  try {
    sample(HarmonicTrajectory::paper(), TimeGrid{0, 2, 5});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(
        std::string(e.what()),
        "invalid time grid: dt: 5 s is larger than the span [0, 2] s: the trajectory would be "
        "one sample");
  }
}

TEST(Validation, WorkspaceRegionNamesEachField) {
  EXPECT_TRUE(WorkspaceRegion{}.validate().empty());
  WorkspaceRegion r;
  r.tilt_max = 4;
  r.torsion_lo = 0.2;
  r.torsion_hi = 0.1;
  r.samples = 0;
  const auto e = r.validate();
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[0].field, "tilt_max");
  ASSERT_TRUE(e[0].range.has_value());
  EXPECT_EQ(e[0].message, "4 is out of range: expected a finite number [0, pi] rad");
  EXPECT_EQ(e[1].field, "torsion_hi");
  ASSERT_TRUE(e[1].range.has_value());
  EXPECT_EQ(e[1].range->lo, 0.2);
  EXPECT_EQ(e[2].str(), "samples: 0 is out of range: expected an integer in [1, 10000000]");
  r = WorkspaceRegion{};
  r.tilt_max = std::numbers::pi;  // closed
  EXPECT_TRUE(r.validate().empty());
  r.samples = WorkspaceRegion::kMaxSamples + 1;
  EXPECT_THROW(workspace_orientations(r), std::invalid_argument);
}

TEST(Validation, DesignParamsNamesEachFieldWithItsRange) {
  DesignParams p;
  p.gamma = std::numbers::pi / 2;
  p.rho2 = -1;
  p.mode = {1, 2, 1};
  p.theta_reference[2] = kInf;
  const auto e = validate(p);
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].str(),
            "gamma: 1.5707963267948966 is out of range: expected a finite number (0, pi/2) rad");
  ASSERT_TRUE(e[0].range.has_value());
  EXPECT_EQ(e[0].range->hi, std::numbers::pi / 2);
  EXPECT_EQ(e[1].str(), "rho2: -1 is out of range: expected a finite number > 0 kg/m");
  EXPECT_EQ(e[2].str(), "mode[1]: expected 1 or -1, got 2");
  EXPECT_FALSE(e[2].range.has_value());
  EXPECT_EQ(e[3].field, "theta_reference[2]");
  // The fields' table is validate()'s: one entry per scalar, found by member.
  ASSERT_EQ(design_fields().size(), static_cast<std::size_t>(kDesignFieldCount));
  EXPECT_STREQ(find_design_field(&DesignParams::rhoP)->name, "rhoP");
  // Model refuses with the same issues.
  try {
    const Model m(p);
    FAIL();
  } catch (const DesignError& err) {
    ASSERT_EQ(err.issues().size(), 4u);
    EXPECT_EQ(err.issues()[1].field, "rho2");
    EXPECT_EQ(err.errors()[1], e[1].str());
  }
}

}  // namespace
}  // namespace spm

namespace spm {
namespace {

/// printf's %.*g in the C locale: the reference append_number must equal.
std::string printf_g(double v, int precision) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

TEST(FormatNumber, AppendNumberIsPrintfsGForEveryPrecisionAndEveryKindOfDouble) {
  std::vector<double> values = {0.0,
                                -0.0,
                                1.0,
                                0.1,
                                0.015,
                                1e15,
                                1e16,
                                1e17,
                                123456789012345678.0,
                                0.30000000000000004,
                                2.5,
                                0.125,
                                9.9999999999999995e-5,
                                std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::min(),
                                std::numeric_limits<double>::denorm_min(),
                                std::numeric_limits<double>::epsilon()};
  std::mt19937_64 rng(11);
  for (int k = 0; k < 20000; ++k) {  // every bit pattern's kind: random finite doubles
    const std::uint64_t bits = rng();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    if (std::isfinite(v)) values.push_back(v);
  }
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  for (int k = 0; k < 20000; ++k) values.push_back(u(rng));  // the magnitudes CSV files hold
  for (double v : values)
    for (int p = 1; p <= 17; ++p) {
      std::string s;
      append_number(s, v, p);
      ASSERT_EQ(s, printf_g(v, p)) << "precision " << p;
    }
  // format_number: the shortest of 15, 16 and 17 digits that reads back, as before.
  for (double v : values) {
    std::string ref;
    for (int p = 15;; ++p) {
      ref = printf_g(v, p);
      if (p >= 17 || std::strtod(ref.c_str(), nullptr) == v) break;
    }
    ASSERT_EQ(format_number(v), ref);
  }
  EXPECT_EQ(format_number(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(format_number(-std::numeric_limits<double>::infinity()), "-inf");
}

}  // namespace
}  // namespace spm
