// Every CSV file a study writes: timeseries.csv (evaluate), sweep.csv (sweep), history.csv
// (optimize), front.csv and all_evaluations.csv (Pareto). Numbers with 17 significant digits,
// empty where undefined.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/optim/design_pareto.hpp"
#include "spm/optim/multistart.hpp"
#include "spm/optim/pareto_methods.hpp"
#include "spm/optim/problem.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/sweep_study.hpp"

namespace spm::studies {

/// Header of timeseries.csv (a fixed contract).
extern const char* const kTimeseriesHeader;

/// timeseries.csv: one row per evaluated sample; the split's columns empty where undefined.
std::string timeseries_csv(const TimeSeries& s);
/// Appends one row of timeseries.csv (with its newline).
void append_timeseries_row(std::string& out, double t, const Eigen::Vector3d& x,
                           const Eigen::Vector3d& theta, const Eigen::Vector3d& thetadot,
                           const Eigen::Vector3d& tau, const Eigen::Vector3d& tau_acc,
                           const Eigen::Vector3d& tau_vel, const Eigen::Vector3d& tau_grav,
                           bool split_defined, double cond, double clearance_deg);
/// sweep.csv: one row per grid point, its axis values, the metric table's columns and why it is
/// infeasible.
/// Its header line (with the newline) and one row.
std::string sweep_csv_header(const StudyConfig& cfg);
/// The metric table's rows that sweep.csv has columns for (workspace ones with a workspace).
std::vector<const MetricDef*> sweep_columns(const StudyConfig& cfg);
void append_sweep_row(std::string& out, const std::vector<const MetricDef*>& cols,
                      const SweepPoint& p);
/// history.csv: every evaluation of every start, in order.
std::string history_csv(const optim::ProblemSpec& spec, const optim::OptimizeResult& r);

/// A design of the merged Pareto front, as front.csv shows it.
struct FrontCsvRow {
  nlohmann::json design;                   ///< the design block with the free keys set
  const optim::PointEval* eval = nullptr;  ///< the design re-evaluated
  std::string method;
  int subproblem = -1;  ///< -1: none (an anchor or NSGA-II)
};
/// front.csv: the design block's keys (header from `design_block`), every optimizable metric
/// (workspace ones with a workspace), the method and subproblem.
std::string front_csv(const nlohmann::json& design_block, const optim::ProblemSpec& spec,
                      const std::vector<FrontCsvRow>& rows);

/// A Pareto method's evaluations, as all_evaluations.csv shows them.
struct MethodCandidates {
  std::string method;
  const std::vector<optim::Candidate>* candidates = nullptr;
};
/// all_evaluations.csv: every evaluation of every method, objectives in natural units.
std::string all_evaluations_csv(const std::vector<optim::Variable>& variables,
                                const std::vector<optim::ObjectiveSpec>& objectives,
                                const std::vector<MethodCandidates>& methods);

}  // namespace spm::studies
