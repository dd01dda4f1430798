// The metric table: every field of Metrics has its row, each row reads its own field, the
// helpers derive names and definedness from it, and the metrics it adds are what they say.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <utility>

#include "spm/evaluate.hpp"
#include "spm/metric_table.hpp"
#include "spm/paper.hpp"

namespace spm {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A Metrics whose every value is distinct (row r, component i: 100 r + i + 1), written through
/// the table, and a workspace result the same way.
void fill(Metrics& m, WorkspaceResult& w) {
  m.split_samples = 5;
  double r = 0;
  for (const MetricDef& d : metric_table()) {
    r += 100;
    for (int i = 0; i < components(d); ++i) metric_slot(d, m, w, i) = r + i + 1;
  }
}

TEST(MetricTable, NamesAreUniqueAndEachRowReadsItsOwnValue) {
  std::set<std::string> names;
  for (const MetricDef& d : metric_table()) EXPECT_TRUE(names.insert(std::string(d.name)).second);
  Metrics m;
  WorkspaceResult w;
  fill(m, w);
  double r = 0;
  for (const MetricDef& d : metric_table()) {
    r += 100;
    for (int i = 0; i < components(d); ++i)
      EXPECT_EQ(metric_component(d, m, &w, i), r + i + 1) << d.name << " " << i;
    EXPECT_EQ(find_metric(d.name), &d);
  }
  // The table's rows are the fields the evaluation fills, named as the result files name them.
  EXPECT_EQ(metric_value(*find_metric("peak_thetadot_rad_per_s"), m, &w),
            m.peak_thetadot_rad_per_s);
  EXPECT_EQ(metric_value(*find_metric("gci"), m, &w), w.gci);
  EXPECT_EQ(find_metric("no_such_metric"), nullptr);
  EXPECT_TRUE(std::isnan(metric_value("no_such_metric", m, std::nullopt)));
}

TEST(MetricTable, MetricSlotIsTheStorageMetricValueReads) {
  Metrics m;
  WorkspaceResult w;
  m.split_samples = 5;  // every row defined
  auto inside = [](const double* p, const void* object, std::size_t size) {
    const auto c = reinterpret_cast<std::uintptr_t>(p);
    const auto b = reinterpret_cast<std::uintptr_t>(object);
    return c >= b && c + sizeof(double) <= b + size;
  };
  std::set<const double*> slots;
  std::size_t in_metrics = 0;
  double v = 0;
  for (const MetricDef& d : metric_table())
    for (int i = 0; i < components(d); ++i) {
      v += 1.5;
      double& s = metric_slot(d, m, w, i);
      // Its own double, of Metrics or (workspace rows only) of WorkspaceResult.
      EXPECT_TRUE(slots.insert(&s).second) << d.name << " " << i;
      if (d.needs_workspace) {
        EXPECT_TRUE(inside(&s, &w, sizeof w)) << d.name;
      } else {
        EXPECT_TRUE(inside(&s, &m, sizeof m)) << d.name << " " << i;
        ++in_metrics;
      }
      s = v;
      EXPECT_EQ(metric_component(d, m, &w, i), v) << d.name << " " << i;
      EXPECT_EQ(metric_slot(d, std::as_const(m), std::as_const(w), i), v) << d.name << " " << i;
      if (!d.vector()) {
        EXPECT_EQ(metric_value(d, m, &w), v) << d.name;
        EXPECT_EQ(metric_value(d.name, m, w), v) << d.name;
      }
    }
  // Every double of Metrics besides its two counts and where the link clearance is smallest
  // (link_clearance_at, not a metric) is one metric's slot.
  EXPECT_EQ(in_metrics,
            (sizeof(Metrics) - 2 * sizeof(std::size_t) - sizeof(LinkClearanceAt)) / sizeof(double));
  // No write went to another row's storage; an undefined value is still there as it is.
  m.split_samples = 0;
  v = 0;
  for (const MetricDef& d : metric_table())
    for (int i = 0; i < components(d); ++i) {
      v += 1.5;
      EXPECT_EQ(metric_slot(d, std::as_const(m), std::as_const(w), i), v) << d.name << " " << i;
      if (d.needs_split) {
        EXPECT_TRUE(std::isnan(metric_component(d, m, &w, i))) << d.name;
      }
    }
}

TEST(MetricTable, AllFiniteChecksEveryRow) {
  Metrics m;
  WorkspaceResult w;
  fill(m, w);
  ASSERT_TRUE(all_finite(m));
  for (const MetricDef& d : metric_table()) {
    if (d.ws_field) continue;  // a workspace result is not part of Metrics
    for (int i = 0; i < components(d); ++i) {
      Metrics bad = m;
      metric_slot(d, bad, w, i) = d.vector() ? kNaN : std::numeric_limits<double>::infinity();
      EXPECT_FALSE(all_finite(bad)) << d.name << " " << i;
    }
  }
}

TEST(MetricTable, UndefinedValuesAreNaNAndComponentNamesCarryTheJoint) {
  Metrics m;
  WorkspaceResult w;
  fill(m, w);
  m.split_samples = 0;
  for (const MetricDef& d : metric_table()) {
    const bool defined = !d.needs_split && !d.needs_workspace;
    EXPECT_EQ(metric_defined(d, m, nullptr), defined) << d.name;
    if (!d.vector()) {
      EXPECT_EQ(std::isnan(metric_value(d, m, nullptr)), !defined) << d.name;
    }
  }
  EXPECT_TRUE(std::isnan(metric_value(*find_metric("peak_torque_per_joint_Nm"), m, &w)));
  EXPECT_EQ(component_name(*find_metric("peak_torque_per_joint_Nm"), 1),
            "peak_torque_per_joint2_Nm");
  EXPECT_EQ(component_name(*find_metric("rms_torque_Nm"), 0), "rms_torque_Nm");
  // Max and Min rows name their per-sample quantity; smooth ones their gradient (gci: the
  // workspace gradient), so every optimizable metric has a derivative. Workspace rows are no
  // pass over samples (workspace_link_clearance_deg is a minimum over orientations).
  for (const MetricDef& d : metric_table()) {
    if (d.vector() || d.needs_workspace) continue;
    EXPECT_EQ(d.kind == MetricKind::Sum, d.sample == SampleQuantity::None) << d.name;
  }
}

TEST(MetricTable, PeakJointSpeedIsTheLargestRateOfTheTimeSeries) {
  // On the paper's design and two other motions: the metric against the series it comes from.
  DesignParams other = paper_design();
  other.alpha1 = 1.2;
  other.beta = 0.8;
  using Fn = HarmonicTerm::Fn;
  // A slow motion off the paper's: psi, phi (kept away from 0), delta each one harmonic.
  const HarmonicTrajectory slow({HarmonicAngle{0.1, {{Fn::Sin, 0.2, 0.5, 0.0}}},
                                 HarmonicAngle{0.4, {{Fn::Cos, 0.1, 0.7, 0.3}}},
                                 HarmonicAngle{-0.2, {{Fn::Sin, 0.3, 0.9, 1.0}}}});
  for (const DesignParams& p : {paper_design(), other}) {
    const Model model(p);
    Data data(model);
    const HarmonicTrajectory paper = HarmonicTrajectory::paper();
    for (const Trajectory* traj : std::initializer_list<const Trajectory*>{&paper, &slow}) {
      const auto samples = sample(*traj, TimeGrid{0, 3, 0.01});
      TimeSeries ts;
      const Evaluation ev = evaluate_trajectory(model, data, samples, EvalOptions{}, &ts);
      ASSERT_TRUE(ev.feasible) << ev.infeasibility.message();
      double peak = 0;
      for (const auto& v : ts.thetadot) peak = std::max(peak, v.cwiseAbs().maxCoeff());
      EXPECT_GT(peak, 0);
      EXPECT_EQ(ev.metrics.peak_thetadot_rad_per_s, peak);
    }
  }
}

}  // namespace
}  // namespace spm
