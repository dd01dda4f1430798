#include "spm/studies/study_json.hpp"

#include <filesystem>

namespace spm::studies {

using json = nlohmann::json;

namespace {
json vec_json(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }
}  // namespace

json tool_json() { return {{"name", "spmopt"}, {"version", SPM_VERSION}}; }

json summary_head(const StudyConfig& cfg) {
  return {{"tool", tool_json()},
          {"study", cfg.resolved["study"]},
          {"seed", nullptr},
          {"config_file", std::filesystem::absolute(cfg.config_path).lexically_normal().string()}};
}

json metrics_json(const Metrics& m, const std::optional<WorkspaceResult>& ws) {
  json j = {{"samples", m.samples}, {"split_samples", m.split_samples}};
  const WorkspaceResult* w = ws ? &*ws : nullptr;
  for (const MetricDef& d : metric_table()) {
    const std::string name(d.name);
    if (d.needs_workspace && !w) continue;  // no workspace block: no key
    if (!metric_defined(d, m, w))
      j[name] = nullptr;
    else if (d.vector())
      j[name] = vec_json(m.*d.vec);
    else
      j[name] = metric_value(d, m, w);
  }
  return j;
}

json infeasible_json(const Infeasibility& inf) {
  return {{"reason", to_string(inf.reason)},
          {"t_s", inf.t},
          {"leg", inf.leg >= 0 ? json(inf.leg + 1) : json(nullptr)},
          {"message", inf.message()}};
}

}  // namespace spm::studies
