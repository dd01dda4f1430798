// The JSON blocks every study's summary file shares (summary.json, result.json, front.json).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>

#include "spm/evaluate.hpp"
#include "spm/metric_table.hpp"
#include "spm/studies/config.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {

/// {"name": "spmopt", "version": ...}
nlohmann::json tool_json();
/// The first keys of an evaluate or sweep summary.json: tool, study, seed (none), config_file.
nlohmann::json summary_head(const StudyConfig& cfg);
/// Every row of the metric table as JSON (null where undefined; workspace rows only with a
/// workspace), with the sample counts.
nlohmann::json metrics_json(const Metrics& m, const std::optional<WorkspaceResult>& ws);
/// Why a design cannot follow the trajectory: reason, t_s, leg (1-based or null), message.
nlohmann::json infeasible_json(const Infeasibility& inf);

}  // namespace spm::studies
