// The explorable parts of the reports (README "Reports"): Chart.js (Debian libjs-chart.js),
// inlined into the one self-contained report.html, with the data it plots embedded as JSON.
// The static gnuplot figures stay beside them (printing, a PDF).
#pragma once

#include <string>
#include <vector>

#include "spm/optim/problem.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/report.hpp"

namespace spm::studies {

/// Chart.js's minified source (SPM_CHARTJS, else Debian's
/// /usr/share/javascript/chart.js/chart.min.js), or empty when it is not installed.
const std::string& chartjs_source();

/// The Pareto report's "Explore the front" section: the front (hover a point for its design
/// and objectives, click it for its torques, condition number and mechanism, shift-click a
/// second to compare), the design variables along the front, linked to it. Every front
/// design is evaluated again here (no workspace) for its curves, downsampled to about
/// kExploreSamples samples. Empty when Chart.js is not installed (a note says so).
std::string pareto_explore_section(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                                   const ParetoFrontView& fv, int threads);
inline constexpr std::size_t kExploreSamples = 100;

/// Chart.js and spmHeatmap(), once per page before the heat maps (empty without Chart.js).
std::string heatmap_script();
/// A sweep heat map's values under the cursor: a Chart.js chart of the grid (each cell a
/// square point coloured as the static map, with gnuplot's palette; its design and value in
/// the tooltip, `note` after it). `values` row-major over (xs, ys) (the last axis fastest),
/// NaN where nothing is shown (`reasons` says why); `log`: the colours on a log scale.
std::string heatmap_explorer(const std::string& id, const std::string& title,
                             const std::string& x_key, const std::vector<double>& xs,
                             const std::string& y_key, const std::vector<double>& ys,
                             const std::string& metric, const std::vector<double>& values,
                             const std::vector<std::string>& reasons, bool log = false,
                             const std::string& note = "");

}  // namespace spm::studies
