#include <limits>
#include <map>

#include "spm/metric_table.hpp"
#include "spm/studies/explore.hpp"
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
std::string atlas_figure(Gnuplot& gp, const StudyConfig& cfg, const SweepSummary& sum,
                         std::size_t m, const AtlasMetric& mt) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const bool always = mt.def->design_only;
  std::string data, bad;
  if (cfg.sweep.size() == 1) {
    for (std::size_t c = 0; c < sum.cell_count(); ++c) {
      const bool ok = sum.cell_shown(c, m);
      data += fmt17(sum.cell_coord(c, 0)) + ' ' + gp_num(ok ? sum.cell_value(c, m) : nan) + '\n';
      if (!ok) bad += fmt17(sum.cell_coord(c, 0)) + " 0\n";
    }
  } else {
    const auto n2 = static_cast<std::size_t>(sum.cells(1));
    for (std::size_t c = 0; c < sum.cell_count(); ++c) {
      const bool ok = sum.cell_shown(c, m);
      const std::string xy = fmt17(sum.cell_center(c, 0)) + ' ' + fmt17(sum.cell_center(c, 1));
      data += xy + ' ' + gp_num(ok ? sum.cell_value(c, m) : nan) + '\n';
      if ((c + 1) % n2 == 0) data += '\n';
      if (!ok) bad += xy + '\n';
    }
  }
  const std::string fd = gp.data(std::string(mt.key) + ".dat", data);
  const std::string fb = gp.data(std::string(mt.key) + "_bad.dat", bad.empty() ? "NaN NaN\n" : bad);
  std::string s;
  if (cfg.sweep.size() == 1) {
    s = "set title " + gp_quote(std::string(mt.label) + " against " + cfg.sweep[0].key) +
        "\nset xlabel " + gp_quote(cfg.sweep[0].key) + "\nset ylabel " + gp_quote(mt.label) +
        "\nset grid\nset key outside right top\n" + (mt.log ? "set logscale y\n" : "") +
        "set y2range [0:1]\nunset y2tics\nplot " + gp_quote(fd) + " using 1:2 with " +
        (sum.binned() ? "lines lw 2" : "linespoints lw 2 pt 7 ps 0.6") +
        " lc rgb '#1f77b4' title 'feasible', " + gp_quote(fb) +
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
  std::string binned;
  if (sum.binned()) {
    binned = " Drawn binned: each ";
    binned += cfg.sweep.size() == 1 ? "point" : "cell";
    binned += " is the mean over " + std::to_string(sum.cell_steps(0));
    if (cfg.sweep.size() > 1) binned += " x " + std::to_string(sum.cell_steps(1));
    binned +=
        " neighbouring designs (fewer in the last cells where the steps do not divide "
        "evenly) of those " +
        std::string(always ? "whose value is finite"
                           : "that are feasible (marked infeasible when none is)") +
        "; sweep.csv holds every design.";
  }
  const std::string caption =
      (always ? std::string(mt.label) +
                    ": a property of the workspace, not of the trajectory, so shown for every "
                    "design."
              : std::string(mt.label) + (cfg.sweep.size() == 1
                                             ? "; infeasible designs marked on the axis."
                                             : "; grey cells with crosses: infeasible designs.")) +
      binned;
  std::string explore;
  if (cfg.sweep.size() == 2) {  // the value under the cursor (Chart.js), beside the static map
    const auto n1 = static_cast<std::size_t>(sum.cells(0)),
               n2 = static_cast<std::size_t>(sum.cells(1));
    std::vector<double> xs(n1), ys(n2), vs(sum.cell_count());
    std::vector<std::string> why(sum.cell_count());
    for (std::size_t c = 0; c < sum.cell_count(); ++c) {
      if (c % n2 == 0) xs[c / n2] = sum.cell_center(c, 0);
      if (c < n2) ys[c] = sum.cell_center(c, 1);
      const bool ok = sum.cell_shown(c, m);
      vs[c] = ok ? sum.cell_value(c, m) : nan;
      why[c] = ok ? "" : always ? "not finite" : "infeasible, or the metric is not defined";
    }
    explore = heatmap_explorer("spm-heat-" + std::string(mt.key),
                               mt.label + " (hover a cell for its value)", cfg.sweep[0].key, xs,
                               cfg.sweep[1].key, ys, std::string(mt.key), vs, why, mt.log,
                               sum.binned() ? "(the mean of the cell's designs)" : "");
  }
  return html::figure(gp.svg_later(s, 760, cfg.sweep.size() == 1 ? 360 : 520), caption) + explore;
}

/// The best feasible point of each atlas metric.
std::string best_table(const StudyConfig& cfg, const SweepSummary& sum,
                       const std::vector<AtlasMetric>& metrics) {
  std::string h =
      "<h2>Best feasible designs</h2>\n<table><tr><th class=\"l\">metric</th><th>best value</th>";
  for (const auto& ax : cfg.sweep) h += "<th>" + ax.key + "</th>";
  h += "</tr>\n";
  for (std::size_t m = 0; m < metrics.size(); ++m) {
    const auto& mt = metrics[m];
    const SweepSummary::Best& b = sum.best(m);
    if (!b.found) continue;
    h += "<tr><td class=\"l\">" + mt.key + (mt.def->higher_is_better ? " (max)" : " (min)") +
         "</td><td>" + fmtg(b.value, 8) + "</td>";
    for (double v : b.at) h += "<td>" + fmtg(v, 8) + "</td>";
    h += "</tr>\n";
  }
  h += "</table>\n";
  return h;
}

/// How many designs are infeasible for each reason (nothing when all are feasible).
std::string reasons_table(const SweepSummary& sum) {
  std::string h;
  if (!sum.reasons().empty()) {
    h += "<h2>Infeasible designs by reason</h2>\n<table><tr><th "
         "class=\"l\">reason</th><th>designs</th></tr>\n";
    for (const auto& [k, v] : sum.reasons())
      h += "<tr><td class=\"l\">" + k + "</td><td>" + std::to_string(v) + "</td></tr>\n";
    h += "</table>\n";
  }
  return h;
}

}  // namespace

std::string sweep_report(const StudyConfig& cfg, const SweepResult& r, const SweepSummary& sum,
                         const StoreView& sv) {
  std::string h = html::head("spmopt report: " + cfg.name);
  h += "<h1>" + html::escape(cfg.name) + ": design-space sweep</h1>\n";
  h += "<p>" + std::to_string(r.points) + " designs over ";
  for (std::size_t a = 0; a < cfg.sweep.size(); ++a)
    h += (a ? " and " : "") + cfg.sweep[a].key + " from " + fmtg(cfg.sweep[a].from) + " to " +
         fmtg(cfg.sweep[a].to) + " (" + std::to_string(cfg.sweep[a].steps) + " steps)";
  h += "; " + std::to_string(sum.feasible()) +
       " feasible over the whole trajectory. Evaluated on " +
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
    if (cfg.sweep.size() == 2) {
      h += heatmap_script();
      if (chartjs_source().empty())
        h += "<p class=\"note\">The explorable maps are not shown: Chart.js is not installed "
             "(Debian libjs-chart.js).</p>\n";
      else
        h += "<p>Below each map, the same map to explore: hover a cell for its design and "
             "value.</p>\n";
    }
    // The atlas' plots drawn side by side (one gnuplot process per thread of the study).
    std::string figs;
    for (std::size_t m = 0; m < metrics.size(); ++m)
      figs += atlas_figure(gp, cfg, sum, m, metrics[m]);
    h += gp.draw_pending(std::move(figs), std::max(1, r.threads));
  }
  h += best_table(cfg, sum, metrics) + reasons_table(sum);
  if (const std::string w = simd_mix_warning(sv); !w.empty())
    h += "<p class=\"note\">Note: " + html::escape(w) + ".</p>\n";
  return h + html::footer(cfg);
}

std::string sweep_partial_report(const StudyConfig& cfg, const StoreView& sv) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
         "<title>spmopt report: " +
         html::escape(cfg.name) + " (partial)</title></head><body>\n<h1>" + html::escape(cfg.name) +
         ": sweep</h1>\n" + partial_banner(sv) + store_section(sv) + "</body></html>\n";
}

}  // namespace spm::studies
