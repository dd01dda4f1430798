#include <limits>
#include <map>

#include "spm/metric_table.hpp"
#include "spm/studies/html.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/report.hpp"

// report.html of a sweep study: the performance atlas.

namespace spm::studies {

namespace {

/// A row of the metric table the atlas shows.
struct AtlasMetric {
  std::string key, label;
  bool log;
  const MetricDef* def;
  double get(const SweepPoint& p) const { return sweep_value(p, *def); }
};

/// The metric table's rows marked for the atlas (workspace ones with a workspace).
std::vector<AtlasMetric> atlas_metrics(const StudyConfig& cfg) {
  std::vector<AtlasMetric> metrics;
  for (const MetricDef& d : metric_table())
    if (d.atlas && (!d.needs_workspace || cfg.workspace))
      metrics.push_back(
          {std::string(d.name),
           std::string(d.label) + (d.unit.empty() ? "" : " (" + std::string(d.unit) + ")"),
           d.log_scale, &d});
  return metrics;
}

/// One metric over the grid: a line for one axis, a map for two; infeasible designs marked.
std::string atlas_figure(Gnuplot& gp, const StudyConfig& cfg, const SweepResult& r,
                         const AtlasMetric& mt) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const bool always = mt.def->design_only;
  std::string data, bad;
  if (cfg.sweep.size() == 1) {
    for (const auto& p : r.points) {
      const bool ok = p.ev.feasible || always;
      data += fmt17(p.values[0]) + ' ' + gp_num(ok ? mt.get(p) : nan) + '\n';
      if (!ok) bad += fmt17(p.values[0]) + " 0\n";
    }
  } else {
    const int n2 = cfg.sweep[1].steps;
    for (std::size_t k = 0; k < r.points.size(); ++k) {
      const auto& p = r.points[k];
      const bool ok = p.ev.feasible || always;
      data +=
          fmt17(p.values[0]) + ' ' + fmt17(p.values[1]) + ' ' + gp_num(ok ? mt.get(p) : nan) + '\n';
      if ((k + 1) % static_cast<std::size_t>(n2) == 0) data += '\n';
      if (!ok) bad += fmt17(p.values[0]) + ' ' + fmt17(p.values[1]) + '\n';
    }
  }
  const std::string fd = gp.data(std::string(mt.key) + ".dat", data);
  const std::string fb = gp.data(std::string(mt.key) + "_bad.dat", bad.empty() ? "NaN NaN\n" : bad);
  std::string s;
  if (cfg.sweep.size() == 1) {
    s = "set title " + gp_quote(std::string(mt.label) + " against " + cfg.sweep[0].key) +
        "\nset xlabel " + gp_quote(cfg.sweep[0].key) + "\nset ylabel " + gp_quote(mt.label) +
        "\nset grid\nset key outside right top\n" + (mt.log ? "set logscale y\n" : "") +
        "set y2range [0:1]\nunset y2tics\nplot " + gp_quote(fd) +
        " using 1:2 with linespoints lw 2 pt 7 ps 0.6 lc rgb '#1f77b4' title 'feasible', " +
        gp_quote(fb) +
        " using 1:(0.03) axes x1y2 with points pt 2 ps 1.2 lc rgb '#d62728' title "
        "'infeasible'\n";
  } else {
    s = "set title " + gp_quote(std::string(mt.label) + (always ? "" : " (crosses: infeasible)")) +
        "\nset xlabel " + gp_quote(cfg.sweep[0].key) + "\nset ylabel " +
        gp_quote(cfg.sweep[1].key) + "\nset cblabel " + gp_quote(mt.label) +
        "\nset palette rgb 33,13,10\nset object 1 rectangle from graph 0,0 to graph 1,1 "
        "behind fillcolor rgb '#dddddd' fillstyle solid noborder\nset autoscale fix\n" +
        (mt.log ? "set logscale cb\n" : "") + "set key outside right bottom\nplot " + gp_quote(fd) +
        " using 1:2:3 with image pixels notitle, " + gp_quote(fb) +
        " using 1:2 with points pt 2 ps 0.8 lc rgb '#000000' title 'infeasible'\n";
  }
  const std::string caption =
      always ? std::string(mt.label) +
                   ": a property of the workspace, not of the trajectory, so shown for every "
                   "design."
             : std::string(mt.label) + (cfg.sweep.size() == 1
                                            ? "; infeasible designs marked on the axis."
                                            : "; grey cells with crosses: infeasible designs.");
  return html::figure(gp.svg(s, 760, cfg.sweep.size() == 1 ? 360 : 520), caption);
}

/// The best feasible point of each atlas metric.
std::string best_table(const StudyConfig& cfg, const SweepResult& r,
                       const std::vector<AtlasMetric>& metrics) {
  std::string h =
      "<h2>Best feasible designs</h2>\n<table><tr><th class=\"l\">metric</th><th>best value</th>";
  for (const auto& ax : cfg.sweep) h += "<th>" + ax.key + "</th>";
  h += "</tr>\n";
  for (const auto& mt : metrics) {
    const SweepPoint* b = best_point(r, *mt.def);
    if (!b) continue;
    h += "<tr><td class=\"l\">" + mt.key + (mt.def->higher_is_better ? " (max)" : " (min)") +
         "</td><td>" + fmtg(mt.get(*b), 8) + "</td>";
    for (double v : b->values) h += "<td>" + fmtg(v, 8) + "</td>";
    h += "</tr>\n";
  }
  h += "</table>\n";
  return h;
}

/// How many designs are infeasible for each reason (nothing when all are feasible).
std::string reasons_table(const SweepResult& r) {
  std::string h;
  std::map<std::string, std::size_t> reasons;
  for (const auto& p : r.points)
    if (!p.ev.feasible) ++reasons[to_string(p.ev.infeasibility.reason)];
  if (!reasons.empty()) {
    h += "<h2>Infeasible designs by reason</h2>\n<table><tr><th "
         "class=\"l\">reason</th><th>designs</th></tr>\n";
    for (const auto& [k, v] : reasons)
      h += "<tr><td class=\"l\">" + k + "</td><td>" + std::to_string(v) + "</td></tr>\n";
    h += "</table>\n";
  }
  return h;
}

}  // namespace

std::string sweep_report(const StudyConfig& cfg, const SweepResult& r) {
  std::string h = html::head("spmopt report: " + cfg.name);
  std::size_t feasible = 0;
  for (const auto& p : r.points) feasible += p.ev.feasible ? 1 : 0;
  h += "<h1>" + html::escape(cfg.name) + ": design-space sweep</h1>\n";
  h += "<p>" + std::to_string(r.points.size()) + " designs over ";
  for (std::size_t a = 0; a < cfg.sweep.size(); ++a)
    h += (a ? " and " : "") + cfg.sweep[a].key + " from " + fmtg(cfg.sweep[a].from) + " to " +
         fmtg(cfg.sweep[a].to) + " (" + std::to_string(cfg.sweep[a].steps) + " steps)";
  h += "; " + std::to_string(feasible) + " feasible over the whole trajectory. Evaluated on " +
       plural(static_cast<std::size_t>(r.threads), "thread") + " in " + fmtg(r.wall_s, 4) +
       " s. Each design: the config's design with the swept keys replaced.</p>\n";
  Model base(cfg.design);
  h += "<h2>Base design</h2>\n" + html::design_table(base);
  const std::vector<AtlasMetric> metrics = atlas_metrics(cfg);
  if (!Gnuplot::available()) {
    h += "<p class=\"bad\">gnuplot was not found on this machine: the plots are omitted (install "
         "gnuplot-nox).</p>\n";
  } else {
    Gnuplot gp;
    h += "<h2>Performance atlas</h2>\n";
    for (const auto& mt : metrics) h += atlas_figure(gp, cfg, r, mt);
  }
  return h + best_table(cfg, r, metrics) + reasons_table(r) + html::footer(cfg);
}

std::string sweep_partial_report(const StudyConfig& cfg, const StoreView& sv) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
         "<title>spmopt report: " +
         html::escape(cfg.name) + " (partial)</title></head><body>\n<h1>" + html::escape(cfg.name) +
         ": sweep</h1>\n" + partial_banner(sv) + store_section(sv) + "</body></html>\n";
}

}  // namespace spm::studies
