// The Pareto study: each method through optim::run_pareto, the merged non-dominated front,
// hypervolume against one reference point, front.csv, front.json, all_evaluations.csv, report.html.
#pragma once

#include <iosfwd>
#include <vector>

#include "spm/optim/design_pareto.hpp"
#include "spm/optim/pareto.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"

namespace spm::studies {

/// A minimized objective vector in natural units: maximized objectives negated back.
optim::ObjectiveVector natural_units(const std::vector<optim::ObjectiveSpec>& objectives,
                                     const optim::ObjectiveVector& f);

/// Runs the study, recording into `store`; returns 0, or 128 + the signal that stopped it.
int run_pareto_study(const StudyConfig& cfg, const RunOptions& opts, StudyStore& store,
                     std::ostream& log);

}  // namespace spm::studies
