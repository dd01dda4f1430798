// The Pareto study: each method through optim::run_pareto, the merged non-dominated front,
// hypervolume against one reference point, front.csv, front.json, all_evaluations.csv, report.html.
#pragma once

#include <iosfwd>

#include "spm/studies/config.hpp"
#include "spm/studies/run.hpp"

namespace spm::studies {

void run_pareto_study(const StudyConfig& cfg, const RunOptions& opts, std::ostream& log);

}  // namespace spm::studies
