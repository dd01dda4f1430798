#include "spm/metric_table.hpp"

#include <cmath>
#include <limits>

namespace spm {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr bool each_row_reads_one_place() {
  for (const MetricDef& d : kMetricTable) {
    const int places = (d.field ? 1 : 0) + (d.vec ? 1 : 0) + (d.ws_field ? 1 : 0);
    if (places != 1 || (d.needs_workspace != (d.ws_field != nullptr))) return false;
    if ((d.kind == MetricKind::Sum) != (d.sample == SampleQuantity::None) && !d.vector() &&
        !d.needs_workspace)
      return false;
  }
  return true;
}
static_assert(each_row_reads_one_place(),
              "a metric row reads exactly one field, and only Max and Min rows have a sample "
              "quantity (workspace rows: none)");

constexpr std::size_t metric_doubles() {
  std::size_t n = 0;
  for (const MetricDef& d : kMetricTable) n += d.field ? 1 : d.vec ? 3 : 0;
  return n;
}
// Every double of Metrics (besides its two counts and where the link clearance is smallest, which
// is not a metric) has its row: a field added to Metrics without one fails here.
static_assert(sizeof(Metrics) == 2 * sizeof(std::size_t) + metric_doubles() * sizeof(double) +
                                     sizeof(LinkClearanceAt),
              "every field of spm::Metrics needs its row in kMetricTable");

const WorkspaceResult kNoWorkspace{};

/// metric_slot's two overloads: D is double or const double.
template <class D, class M, class W>
D& slot(const MetricDef& d, M& m, W& ws, int i) {
  if (d.vec) return (m.*d.vec)[i];
  if (d.ws_field) return ws.*d.ws_field;
  return m.*d.field;
}
}  // namespace

const char* to_string(MetricKind k) {
  switch (k) {
    case MetricKind::Sum:
      return "sum";
    case MetricKind::Max:
      return "max";
    case MetricKind::Min:
      return "min";
  }
  return "unknown";
}

const char* row_name(SampleQuantity q) {
  switch (q) {
    case SampleQuantity::Torque:
      return "the torque row";
    case SampleQuantity::Thetadot:
      return "the joint-speed row";
    case SampleQuantity::Cond:
      return "the condition-number row";
    case SampleQuantity::Serial:
      return "the serial-margin row";
    case SampleQuantity::Parallel:
      return "the parallel-margin row";
    case SampleQuantity::Clearance:
      return "the link-clearance row";
    case SampleQuantity::None:
      break;
  }
  return "a row";
}

const char* part_name(SampleQuantity q) { return q == SampleQuantity::Serial ? "leg" : "joint"; }

double sample_value(SampleQuantity q, const TimeSeries& s, std::size_t k, int i) {
  switch (q) {
    case SampleQuantity::Torque:
      return s.tau[k][i];
    case SampleQuantity::Thetadot:
      return s.thetadot[k][i];
    case SampleQuantity::Cond:
      return s.cond[k];
    case SampleQuantity::Serial:
      return s.serial[k][i];
    case SampleQuantity::Parallel:
      return s.parallel[k];
    case SampleQuantity::Clearance:
      return s.link_clearance_deg[k];
    case SampleQuantity::None:
      break;
  }
  return kNaN;
}

const DesignDual& sample_dual(SampleQuantity q, const TrajectoryGradient& g, std::size_t k, int i) {
  switch (q) {
    case SampleQuantity::Torque:
      return g.tau[k][i];
    case SampleQuantity::Thetadot:
      return g.thetadot[k][i];
    case SampleQuantity::Cond:
      return g.cond[k];
    case SampleQuantity::Serial:
      return g.serial[k][i];
    case SampleQuantity::Clearance:
      return g.link_clearance_deg[k];
    case SampleQuantity::Parallel:
    case SampleQuantity::None:
      break;
  }
  return g.parallel[k];
}

const MetricDef* find_metric(std::string_view name) {
  for (const MetricDef& d : kMetricTable)
    if (d.name == name) return &d;
  return nullptr;
}

bool metric_defined(const MetricDef& d, const Metrics& m, const WorkspaceResult* ws) {
  if (d.needs_workspace && !ws) return false;
  if (d.needs_split && m.split_samples == 0) return false;
  return true;
}

double& metric_slot(const MetricDef& d, Metrics& m, WorkspaceResult& ws, int i) {
  return slot<double>(d, m, ws, i);
}

double metric_slot(const MetricDef& d, const Metrics& m, const WorkspaceResult& ws, int i) {
  return slot<const double>(d, m, ws, i);
}

double metric_component(const MetricDef& d, const Metrics& m, const WorkspaceResult* ws, int i) {
  if (!metric_defined(d, m, ws)) return kNaN;
  if (!d.vector() && i != 0) return kNaN;
  // Without a workspace no row that reads one is defined: kNoWorkspace is never read.
  return metric_slot(d, m, ws ? *ws : kNoWorkspace, i);
}

double metric_value(const MetricDef& d, const Metrics& m, const WorkspaceResult* ws) {
  return d.vector() ? kNaN : metric_component(d, m, ws, 0);
}

double metric_value(std::string_view name, const Metrics& m,
                    const std::optional<WorkspaceResult>& ws) {
  const MetricDef* d = find_metric(name);
  return d ? metric_value(*d, m, ws ? &*ws : nullptr) : kNaN;
}

std::string component_name(const MetricDef& d, int i) {
  std::string n(d.name);
  if (!d.vector()) return n;
  const std::size_t u = n.rfind('_');
  return n.substr(0, u) + std::to_string(i + 1) + n.substr(u);
}

bool all_finite(const Metrics& m) {
  for (const MetricDef& d : kMetricTable) {
    if (d.ws_field) continue;  // not part of Metrics
    for (int i = 0; i < components(d); ++i)
      if (!std::isfinite(metric_slot(d, m, kNoWorkspace, i))) return false;
  }
  return true;
}

}  // namespace spm
