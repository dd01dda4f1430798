#include "spm/studies/csv_writers.hpp"

#include "spm/studies/output.hpp"
#include "spm/studies/pareto_study.hpp"

namespace spm::studies {

using json = nlohmann::json;

const char* const kTimeseriesHeader =
    "t_s,psi_rad,phi_rad,delta_rad,theta1_rad,theta2_rad,theta3_rad,thetadot1_rad_per_s,"
    "thetadot2_rad_per_s,thetadot3_rad_per_s,tau1_Nm,tau2_Nm,tau3_Nm,tau_acc1_Nm,tau_acc2_Nm,"
    "tau_acc3_Nm,tau_vel1_Nm,tau_vel2_Nm,tau_vel3_Nm,tau_grav1_Nm,tau_grav2_Nm,tau_grav3_Nm,cond_J,"
    "link_clearance_deg";

namespace {

void put3(std::string& row, const Eigen::Vector3d& v, bool defined = true) {
  for (int i = 0; i < 3; ++i) {
    row += ',';
    if (defined) append17(row, v[i]);
  }
}

/// The working modes as front.csv writes them: "1 -1 1".
std::string join_modes(const json& a) {
  std::string s;
  for (std::size_t i = 0; i < a.size(); ++i) s += (i ? " " : "") + a[i].dump();
  return s;
}

std::string subproblem_cell(int subproblem) {
  return subproblem >= 0 ? std::to_string(subproblem) : std::string();
}

}  // namespace

void append_timeseries_row(std::string& out, double t, const Eigen::Vector3d& x,
                           const Eigen::Vector3d& theta, const Eigen::Vector3d& thetadot,
                           const Eigen::Vector3d& tau, const Eigen::Vector3d& tau_acc,
                           const Eigen::Vector3d& tau_vel, const Eigen::Vector3d& tau_grav,
                           bool split_defined, double cond, double clearance_deg) {
  append17(out, t);
  put3(out, x);
  put3(out, theta);
  put3(out, thetadot);
  put3(out, tau);
  put3(out, tau_acc, split_defined);
  put3(out, tau_vel, split_defined);
  put3(out, tau_grav, split_defined);
  out += ',';
  append17(out, cond);
  out += ',';
  append17(out, clearance_deg);
  out += '\n';
}

std::string timeseries_csv(const TimeSeries& s) {
  std::string out = std::string(kTimeseriesHeader) + "\n";
  out.reserve(s.t.size() * 440);
  for (std::size_t k = 0; k < s.t.size(); ++k)
    append_timeseries_row(out, s.t[k], s.x[k], s.theta[k], s.thetadot[k], s.tau[k], s.tau_acc[k],
                          s.tau_vel[k], s.tau_grav[k], s.split_defined[k] != 0, s.cond[k],
                          s.link_clearance_deg[k]);
  return out;
}

std::vector<const MetricDef*> sweep_columns(const StudyConfig& cfg) {
  std::vector<const MetricDef*> cols;
  for (const MetricDef& d : metric_table())
    if (!d.needs_workspace || cfg.workspace) cols.push_back(&d);
  return cols;
}

std::string sweep_csv_header(const StudyConfig& cfg) {
  std::string out;
  for (const auto& ax : cfg.sweep) out += ax.key + ",";
  out += "feasible";
  for (const MetricDef* d : sweep_columns(cfg))
    for (int i = 0; i < components(*d); ++i) out += "," + component_name(*d, i);
  return out + ",infeasible_reason,infeasible_t_s,infeasible_leg\n";
}

void append_sweep_row(std::string& row, const std::vector<const MetricDef*>& cols,
                      const SweepPoint& p) {
  for (double v : p.values) {
    append17(row, v);
    row += ',';
  }
  const bool f = p.ev.feasible;
  row += f ? "true" : "false";
  const WorkspaceResult* w = p.workspace ? &*p.workspace : nullptr;
  // Empty where undefined: a trajectory metric of an infeasible design, a split without samples.
  for (const MetricDef* d : cols) {
    const bool defined = (f || d->design_only) && metric_defined(*d, p.ev.metrics, w);
    for (int i = 0; i < components(*d); ++i) {
      row += ',';
      if (defined) append17(row, metric_component(*d, p.ev.metrics, w, i));
    }
  }
  if (f) {
    row += ",,,";
  } else {
    row +=
        std::string(",") + to_string(p.ev.infeasibility.reason) + "," +
        fmt17(p.ev.infeasibility.t) + "," +
        (p.ev.infeasibility.leg >= 0 ? std::to_string(p.ev.infeasibility.leg + 1) : std::string());
  }
  row += "\n";
}

std::string history_csv(const optim::ProblemSpec& spec, const optim::OptimizeResult& r) {
  std::string out = "start,index";
  for (const auto& v : spec.variables) out += "," + v.key;
  out += ",objective_" + spec.objective;
  for (std::size_t c = 0; c < spec.constraints.size(); ++c)
    out += ",c" + std::to_string(c) + "_" + spec.constraints[c].metric;
  out += ",feasible,follows_trajectory,infeasible_reason\n";
  for (const auto& s : r.starts)
    for (std::size_t k = 0; k < s.history.size(); ++k) {
      const optim::PointEval& p = s.history[k];
      std::string row = std::to_string(s.index) + "," + std::to_string(k);
      for (double v : p.x) row += "," + fmt17(v);
      row += "," + fmt17(p.objective);
      for (double v : p.constraints) row += "," + fmt17(v);
      row += std::string(",") + (p.feasible ? "true" : "false") + "," +
             (p.design_feasible ? "true" : "false") + "," +
             (p.design_feasible ? "" : to_string(p.infeasibility.reason));
      out += row + "\n";
    }
  return out;
}

/// A design block's cells, flattened: a number as itself, an array as its entries joined by
/// spaces (a matrix's rows by "; "), a string as is, an object's members under "key.member".
static void design_cells(const json& block, const std::string& prefix,
                         std::vector<std::pair<std::string, std::string>>& out) {
  for (auto it = block.begin(); it != block.end(); ++it) {
    const json& v = it.value();
    const std::string key = prefix + it.key();
    if (v.is_object()) {
      design_cells(v, key + ".", out);
    } else if (v.is_array()) {
      std::string cell;
      for (std::size_t i = 0; i < v.size(); ++i)
        cell += (i ? (v[i].is_array() ? "; " : " ") : "") +
                (v[i].is_array() ? join_modes(v[i]) : v[i].dump());
      out.emplace_back(key, cell);
    } else {
      out.emplace_back(key, v.is_string() ? v.get<std::string>() : fmt17(v.get<double>()));
    }
  }
}

std::string front_csv(const json& design_block, const optim::ProblemSpec& spec,
                      const std::vector<FrontCsvRow>& rows) {
  std::string out;
  std::vector<std::pair<std::string, std::string>> header;
  design_cells(design_block, "", header);
  for (const auto& [key, cell] : header) out += key + ",";
  for (const MetricDef* mi : optim::optimizable_metrics())
    if (!mi->needs_workspace || spec.orientations) out += std::string(mi->name) + ",";
  out += "method,subproblem\n";
  for (const FrontCsvRow& p : rows) {
    std::string row;
    std::vector<std::pair<std::string, std::string>> cells;
    design_cells(p.design, "", cells);
    for (const auto& [key, cell] : cells) row += cell + ",";
    for (const MetricDef* mi : optim::optimizable_metrics())
      if (!mi->needs_workspace || spec.orientations)
        row += fmt17(metric_value(mi->name, p.eval->metrics, p.eval->workspace)) + ",";
    row += p.method + "," + subproblem_cell(p.subproblem) + "\n";
    out += row;
  }
  return out;
}

std::string all_evaluations_csv(const std::vector<optim::Variable>& variables,
                                const std::vector<optim::ObjectiveSpec>& objectives,
                                const std::vector<MethodCandidates>& methods) {
  std::string out = "method,subproblem";
  for (const auto& v : variables) out += "," + v.key;
  for (const auto& o : objectives) out += "," + o.metric;
  out += ",feasible\n";
  for (const auto& m : methods)
    for (const auto& c : *m.candidates) {
      std::string row = m.method + "," + subproblem_cell(c.subproblem);
      for (double v : c.x) row += "," + fmt17(v);
      for (double v : natural_units(objectives, c.f)) row += "," + fmt17(v);
      out += row + "," + (c.feasible ? "true" : "false") + "\n";
    }
  return out;
}

}  // namespace spm::studies
