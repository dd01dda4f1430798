// The metrics of docs/CONVENTIONS.md section 7, one row each: the only list of them. Result files,
// the terminal, CSV and HTML tables, the store's codec, the optimizer's metric lookup and its
// gradients all read this table; adding a metric is a row here, its computation in
// evaluate_trajectory (and trajectory_gradient), and its tests.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "spm/evaluate.hpp"
#include "spm/gradient.hpp"
#include "spm/workspace.hpp"

namespace spm {

/// Sum: a smooth aggregate (a sum, mean or RMS over the samples, or a property of the design),
/// differentiable where the design is feasible. Max: a maximum over the samples (and joints).
/// Min: a minimum over the samples (and legs). Max and Min metrics are not smooth; a gradient
/// solver takes them in epigraph form, one row per sample (and joint) of their quantity.
enum class MetricKind { Sum, Max, Min };
const char* to_string(MetricKind k);  ///< "sum", "max", "min"

/// The per-sample quantity a Max or Min metric is the extremum of.
enum class SampleQuantity { None, Torque, Thetadot, Cond, Serial, Parallel, Clearance };
/// Values per sample: 3 (one per joint or leg) or 1.
constexpr int per_sample(SampleQuantity q) {
  return q == SampleQuantity::Torque || q == SampleQuantity::Thetadot || q == SampleQuantity::Serial
             ? 3
             : 1;
}
/// Whether the metric is of the quantity's absolute value (then its epigraph rows are squared:
/// (q / s)^2 <= t^2).
constexpr bool of_absolute_value(SampleQuantity q) {
  return q == SampleQuantity::Torque || q == SampleQuantity::Thetadot;
}
/// For messages: "the torque row", with "joint" or "leg" for its index.
const char* row_name(SampleQuantity q);
const char* part_name(SampleQuantity q);
/// The quantity at sample k, joint or leg i, from a time series and from a gradient.
double sample_value(SampleQuantity q, const TimeSeries& s, std::size_t k, int i);
const DesignDual& sample_dual(SampleQuantity q, const TrajectoryGradient& g, std::size_t k, int i);

struct MetricDef {
  std::string_view name;   ///< the JSON key, CSV header and config name
  std::string_view unit;   ///< "N m", "rad/s", "" for a ratio
  std::string_view label;  ///< the terminal's words
  std::string_view what;   ///< one line for the report's table
  MetricKind kind = MetricKind::Sum;
  bool higher_is_better = false;  ///< which end a sweep's "best" and a report call good
  bool needs_split = false;       ///< defined only where the split has samples
  bool needs_workspace = false;   ///< defined only with a workspace region
  /// Defined at designs that do not follow the trajectory (a property of the design or of the
  /// workspace): written even for infeasible sweep points.
  bool design_only = false;
  bool atlas = false;  ///< plotted and ranked in a sweep's report
  bool log_scale = false;
  int digits = 8;  ///< significant digits in the terminal (tables in reports: 2 more)
  /// Where its value lives: exactly one of these (vec: three values, one per joint).
  double Metrics::*field = nullptr;
  Eigen::Vector3d Metrics::*vec = nullptr;
  double WorkspaceResult::*ws_field = nullptr;
  /// Its design gradient: a smooth aggregate of trajectory_gradient, or the extremum of a
  /// per-sample quantity (gci's is workspace_gci_gradient's). None: it cannot be optimized.
  DesignDual TrajectoryGradient::*dual = nullptr;
  SampleQuantity sample = SampleQuantity::None;

  constexpr bool vector() const { return vec != nullptr; }
  /// An objective or a bound of an optimization: a scalar with a gradient.
  constexpr bool optimizable() const {
    return !vector() && (dual != nullptr || sample != SampleQuantity::None || name == "gci");
  }
};

// clang-format off
inline constexpr std::array<MetricDef, 21> kMetricTable{{
  {.name = "peak_torque_Nm", .unit = "N m", .label = "peak torque",
   .what = "max over samples and joints of |tau_i|",
   .kind = MetricKind::Max, .atlas = true, .field = &Metrics::peak_torque_Nm, .sample = SampleQuantity::Torque},
  {.name = "peak_torque_per_joint_Nm", .unit = "N m", .label = "peak torque per joint",
   .what = "max over samples of |tau_i|",
   .kind = MetricKind::Max, .vec = &Metrics::peak_torque_per_joint_Nm},
  {.name = "rms_torque_Nm", .unit = "N m", .label = "RMS torque",
   .what = "RMS over samples and joints of tau_i",
   .atlas = true, .field = &Metrics::rms_torque_Nm, .dual = &TrajectoryGradient::rms_torque},
  {.name = "rms_torque_per_joint_Nm", .unit = "N m", .label = "RMS torque per joint",
   .what = "RMS over samples of tau_i",
   .vec = &Metrics::rms_torque_per_joint_Nm},
  {.name = "rms_tau_acc_Nm", .unit = "N m", .label = "RMS acceleration term",
   .what = "RMS of tau_acc over the split samples",
   .needs_split = true, .field = &Metrics::rms_tau_acc_Nm, .dual = &TrajectoryGradient::rms_tau_acc},
  {.name = "rms_tau_vel_Nm", .unit = "N m", .label = "RMS velocity term",
   .what = "RMS of tau_vel over the split samples",
   .needs_split = true, .field = &Metrics::rms_tau_vel_Nm, .dual = &TrajectoryGradient::rms_tau_vel},
  {.name = "rms_tau_grav_Nm", .unit = "N m", .label = "RMS gravity term",
   .what = "RMS of tau_grav over the split samples",
   .needs_split = true, .field = &Metrics::rms_tau_grav_Nm, .dual = &TrajectoryGradient::rms_tau_grav},
  {.name = "rms_tau_split_Nm", .unit = "N m", .label = "RMS torque (split samples)",
   .what = "RMS of tau over the split samples",
   .needs_split = true, .field = &Metrics::rms_tau_split_Nm, .dual = &TrajectoryGradient::rms_tau_split},
  {.name = "gravity_rms_share", .unit = "", .label = "gravity share of RMS",
   .what = "rms(tau_grav) / rms(tau) over the split samples",
   .needs_split = true, .digits = 6, .field = &Metrics::gravity_rms_share, .dual = &TrajectoryGradient::gravity_rms_share},
  {.name = "min_cond", .unit = "", .label = "condition number min",
   .what = "min over samples of kappa(J)",
   .kind = MetricKind::Min, .field = &Metrics::min_cond, .sample = SampleQuantity::Cond},
  {.name = "max_cond", .unit = "", .label = "condition number max",
   .what = "max over samples of kappa(J)",
   .kind = MetricKind::Max, .atlas = true, .log_scale = true, .field = &Metrics::max_cond, .sample = SampleQuantity::Cond},
  {.name = "mean_inverse_cond", .unit = "", .label = "mean 1/kappa",
   .what = "mean over samples of 1/kappa(J)",
   .higher_is_better = true, .atlas = true, .field = &Metrics::mean_inverse_cond, .dual = &TrajectoryGradient::mean_inverse_cond},
  {.name = "energy_J", .unit = "J", .label = "actuator energy",
   .what = "integral over time of sum |tau_i thetadot_i|",
   .field = &Metrics::energy_J, .dual = &TrajectoryGradient::energy},
  {.name = "peak_thetadot_rad_per_s", .unit = "rad/s", .label = "peak joint speed",
   .what = "max over samples and joints of |thetadot_i|",
   .kind = MetricKind::Max, .field = &Metrics::peak_thetadot_rad_per_s, .sample = SampleQuantity::Thetadot},
  {.name = "serial_margin", .unit = "", .label = "serial margin",
   .what = "min over samples and legs of |B_ii| / (sin a1 sin a2)",
   .kind = MetricKind::Min, .higher_is_better = true, .digits = 6, .field = &Metrics::serial_margin, .sample = SampleQuantity::Serial},
  {.name = "parallel_margin", .unit = "", .label = "parallel margin",
   .what = "min over samples of |det A| / sin(a2)^3",
   .kind = MetricKind::Min, .higher_is_better = true, .digits = 6, .field = &Metrics::parallel_margin, .sample = SampleQuantity::Parallel},
  {.name = "link_clearance_deg", .unit = "deg", .label = "link clearance",
   .what = "min over samples and checked link pairs of the arcs' geodesic distance (0: links cross)",
   .kind = MetricKind::Min, .higher_is_better = true, .atlas = true, .digits = 6, .field = &Metrics::link_clearance_deg, .sample = SampleQuantity::Clearance},
  {.name = "moving_mass_kg", .unit = "kg", .label = "moving mass",
   .what = "3 proximal + 3 distal links + platform + payload",
   .design_only = true, .field = &Metrics::moving_mass_kg, .dual = &TrajectoryGradient::moving_mass},
  {.name = "gci", .unit = "", .label = "GCI (workspace)",
   .what = "mean 1/kappa over the workspace region",
   .higher_is_better = true, .needs_workspace = true, .design_only = true, .atlas = true, .digits = 6, .ws_field = &WorkspaceResult::gci},
  {.name = "workspace_reachable_share", .unit = "", .label = "reachable share (workspace)",
   .what = "share of the workspace region reached regularly in the working modes",
   .higher_is_better = true, .needs_workspace = true, .design_only = true, .digits = 6, .ws_field = &WorkspaceResult::reachable_share},
  {.name = "workspace_link_clearance_deg", .unit = "deg", .label = "link clearance (workspace)",
   .what = "min over the reachable workspace orientations and checked link pairs of the arcs' geodesic distance",
   .kind = MetricKind::Min, .higher_is_better = true, .needs_workspace = true, .design_only = true, .atlas = true, .digits = 6, .ws_field = &WorkspaceResult::link_clearance_deg},
}};
// clang-format on

inline constexpr std::span<const MetricDef> metric_table() { return kMetricTable; }
/// The row named `name`, or null.
const MetricDef* find_metric(std::string_view name);

/// Whether the metric has a value for this evaluation: its split has samples, its workspace was
/// evaluated.
bool metric_defined(const MetricDef& d, const Metrics& m, const WorkspaceResult* ws);
/// A scalar metric's value, NaN where it is not defined (and for a vector metric).
double metric_value(const MetricDef& d, const Metrics& m, const WorkspaceResult* ws);
/// By name: NaN for an unknown name too.
double metric_value(std::string_view name, const Metrics& m,
                    const std::optional<WorkspaceResult>& ws);
/// Component i of a metric: the scalar for i = 0, or the joint's value of a vector metric.
double metric_component(const MetricDef& d, const Metrics& m, const WorkspaceResult* ws, int i);
/// Where component i of a metric is stored (i = 0 for a scalar, the joint 0..2 of a vector
/// metric): its `field` of `m`, entry i of its `vec` of `m`, or its `ws_field` of `ws`. Code that
/// reads or writes every metric's values through the table (metric_component, all_finite, the
/// store's codec) goes through it instead of testing field, vec and ws_field itself. The value
/// as it is stored, defined or not (metric_component is NaN where it is not defined).
double& metric_slot(const MetricDef& d, Metrics& m, WorkspaceResult& ws, int i);
double metric_slot(const MetricDef& d, const Metrics& m, const WorkspaceResult& ws, int i);
/// The CSV header of component i: the name, or with the joint number before its unit suffix
/// ("peak_torque_per_joint_Nm" -> "peak_torque_per_joint2_Nm").
std::string component_name(const MetricDef& d, int i);
inline int components(const MetricDef& d) { return d.vector() ? 3 : 1; }

}  // namespace spm
