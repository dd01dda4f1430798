#include "spm/studies/store_codec.hpp"

#include <cmath>
#include <limits>

#include "spm/metric_table.hpp"

namespace spm::studies::codec {

namespace {
constexpr int kReasons = static_cast<int>(Reason::EmptyTrajectory) + 1;
const char* const kHead[] = {
    "follows_trajectory", "infeasible_reason", "infeasible_t_s", "infeasible_leg",
    "workspace",          "workspace_samples", "samples",        "split_samples"};
const char* const kPose[] = {"infeasible_psi_rad", "infeasible_phi_rad", "infeasible_delta_rad"};
/// Where link_clearance_deg is smallest (Metrics::link_clearance_at; links -1 when no pair).
const char* const kClearanceAt[] = {"link_clearance_t_s", "link_clearance_link_a",
                                    "link_clearance_link_b"};
constexpr std::size_t kHeadSize = std::size(kHead);
}  // namespace

const std::vector<std::string>& model_columns() {
  static const std::vector<std::string> c = [] {
    std::vector<std::string> v(std::begin(kHead), std::end(kHead));
    for (const MetricDef& d : metric_table())
      for (int i = 0; i < components(d); ++i) v.push_back(component_name(d, i));
    v.insert(v.end(), std::begin(kPose), std::end(kPose));
    v.insert(v.end(), std::begin(kClearanceAt), std::end(kClearanceAt));
    return v;
  }();
  return c;
}

const std::vector<std::string>& reason_names() {
  static const std::vector<std::string> r = [] {
    std::vector<std::string> v;
    for (int i = 0; i < kReasons; ++i) v.push_back(to_string(static_cast<Reason>(i)));
    return v;
  }();
  return r;
}

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ",") + n;
  return s;
}

std::vector<std::string> split(const std::string& names) {
  std::vector<std::string> v;
  std::size_t a = 0;
  while (a <= names.size() && !names.empty()) {
    const std::size_t b = names.find(',', a);
    v.push_back(names.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return v;
}

Layout::Layout(const std::vector<std::string>& columns, const std::vector<std::string>& reasons)
    : size_(columns.size()) {
  for (const std::string& want : model_columns()) {
    std::size_t k = 0;
    while (k < columns.size() && columns[k] != want) ++k;
    if (k == columns.size()) missing_.push_back(want);
    at_.push_back(k);
  }
  for (const std::string& name : reasons) {
    int code = -1;
    for (int i = 0; i < kReasons; ++i)
      if (name == reason_names()[static_cast<std::size_t>(i)]) code = i;
    if (code < 0) missing_.push_back("reason " + name);
    reason_.push_back(code);
  }
}

std::vector<double> encode(const optim::PointEval& p) {
  const Metrics& m = p.metrics;
  const WorkspaceResult* w = p.workspace ? &*p.workspace : nullptr;
  const WorkspaceResult none{};  // without a workspace its rows are 0, as WorkspaceResult{}'s
  std::vector<double> b = {p.design_feasible ? 1.0 : 0.0,
                           static_cast<double>(static_cast<int>(p.infeasibility.reason)),
                           p.infeasibility.t,
                           static_cast<double>(p.infeasibility.leg),
                           w ? 1.0 : 0.0,
                           w ? static_cast<double>(w->samples) : 0.0,
                           static_cast<double>(m.samples),
                           static_cast<double>(m.split_samples)};
  // Every value as it is, defined or not (a split metric without split samples is 0 there).
  for (const MetricDef& d : metric_table())
    for (int i = 0; i < components(d); ++i) b.push_back(metric_slot(d, m, w ? *w : none, i));
  for (int i = 0; i < 3; ++i) b.push_back(p.infeasibility.x[i]);
  b.push_back(m.link_clearance_at.t_s);
  b.push_back(static_cast<double>(m.link_clearance_at.link_a));
  b.push_back(static_cast<double>(m.link_clearance_at.link_b));
  return b;
}

bool Layout::decode(const std::vector<double>& b, optim::PointEval& p) const {
  if (b.size() != size_ || !missing_.empty()) return false;
  auto get = [&](std::size_t col) { return b[at_[col]]; };
  const double code = get(1);
  if (!(code >= 0 && code < static_cast<double>(reason_.size())) ||
      reason_[static_cast<std::size_t>(code)] < 0)
    return false;
  p.design_feasible = get(0) != 0;
  p.infeasibility.reason = static_cast<Reason>(reason_[static_cast<std::size_t>(code)]);
  p.infeasibility.t = get(2);
  p.infeasibility.leg = static_cast<int>(get(3));
  Metrics& m = p.metrics;
  m.samples = static_cast<std::size_t>(get(6));
  m.split_samples = static_cast<std::size_t>(get(7));
  WorkspaceResult w;
  w.samples = static_cast<std::size_t>(get(5));
  std::size_t col = kHeadSize;
  for (const MetricDef& d : metric_table())
    for (int i = 0; i < components(d); ++i) metric_slot(d, m, w, i) = get(col++);
  if (get(4) != 0) p.workspace = w;
  for (int i = 0; i < 3; ++i) p.infeasibility.x[i] = get(col++);
  m.link_clearance_at.t_s = get(col++);
  m.link_clearance_at.link_a = static_cast<int>(get(col++));
  m.link_clearance_at.link_b = static_cast<int>(get(col++));
  return true;
}

}  // namespace spm::studies::codec
