#include <algorithm>
#include <cmath>
#include <utility>

#include "spm/studies/explore.hpp"
#include "spm/studies/html.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/report.hpp"

// report.html of a Pareto study.

namespace spm::studies {

namespace {

/// The objectives, variables and constraints; how many designs the front has.
std::string problem_paragraph(const ParetoConfig& pc, const optim::ProblemSpec& spec,
                              const ParetoFrontView& fv) {
  const std::size_t m = pc.objectives.size();
  std::string h = "<p>Objectives: ";
  for (std::size_t i = 0; i < m; ++i)
    h += (i ? ", " : "") + std::string(pc.objectives[i].maximize ? "maximize " : "minimize ") +
         "<b>" + pc.objectives[i].metric + "</b>";
  h += ". Variables: ";
  for (std::size_t j = 0; j < spec.variables.size(); ++j)
    h += (j ? ", " : "") + spec.variables[j].key + " in [" + fmtg(spec.variables[j].lo) + ", " +
         fmtg(spec.variables[j].hi) + "]";
  h += ". Constraints: ";
  if (spec.constraints.empty()) h += "none";
  for (std::size_t c = 0; c < spec.constraints.size(); ++c)
    h += (c ? ", " : "") + spec.constraints[c].metric +
         (spec.constraints[c].min ? " &gt;= " + fmtg(*spec.constraints[c].min) : "") +
         (spec.constraints[c].max ? " &lt;= " + fmtg(*spec.constraints[c].max) : "");
  h += ". The front is the non-dominated set of every feasible design evaluated by every method, "
       "duplicates "
       "removed: " +
       std::to_string(fv.points.size()) + " designs; " + std::to_string(fv.dominating.size()) +
       " of them dominate the design block's design.</p>\n";
  return h;
}

/// A largest gap (normalized) to 3 significant digits, or "-" where there is none.
std::string gap_cell(double g) { return std::isfinite(g) ? fmtg(g, 3) : std::string("-"); }

/// Each method's evaluations, faults, front, hypervolume and largest gap, and the merged
/// front's; the untrusted ones; the stretches of the merged front a method misses.
std::string methods_section(const ParetoConfig& pc, const std::vector<ParetoMethodView>& views,
                            const ParetoFrontView& fv) {
  bool reference = false;
  for (const auto& v : views) reference = reference || v.reference_share >= 0;
  std::string h =
      "<h2>Methods</h2>\n<table><tr><th class=\"l\">method</th><th>evaluations</th>"
      "<th>faults</th><th>failed solver runs</th><th>front points</th>"
      "<th>hypervolume</th><th>of the merged front</th>" +
      std::string(reference ? "<th>of the reference front</th>" : "") +
      "<th>spacing</th><th>largest gap</th><th>time (s)</th></tr>\n";
  std::string warnings, holes;
  std::size_t evaluations = 0;
  for (const auto& v : views) {
    evaluations += v.evaluations;
    h += "<tr><td class=\"l\">" + v.name +
         (v.error.empty() ? "" : " <span class=\"bad\">" + html::escape(v.error) + "</span>") +
         (v.holes ? std::string(" <span class=\"bad\">(holes)</span>") : std::string()) +
         "</td><td>" + std::to_string(v.evaluations) + "</td><td" +
         (2 * v.faults > v.evaluations ? " class=\"bad\"" : "") + ">" + std::to_string(v.faults) +
         "</td><td>" +
         (v.solver_runs ? std::to_string(v.failed_runs) + " of " + std::to_string(v.solver_runs)
                        : std::string("-")) +
         "</td><td>" + std::to_string(v.front.size()) + "</td><td>" + fmtg(v.hypervolume, 8) +
         "</td><td>" +
         (v.warning.empty() ? fmtg(100 * v.ratio, 5) + "%"
                            : std::string("<span class=\"bad\">not shown</span>")) +
         (reference ? "</td><td>" + (v.warning.empty() && v.reference_share >= 0
                                         ? fmtg(100 * v.reference_share, 5) + "%"
                                         : std::string("<span class=\"bad\">not shown</span>"))
                    : std::string()) +
         "</td><td>" + fmtg(v.spacing, 4) + "</td><td" + (v.holes ? " class=\"bad\"" : "") + ">" +
         gap_cell(v.largest_gap) + "</td><td>" + fmtg(v.seconds, 4) + "</td></tr>\n";
    if (!v.warning.empty())
      warnings += "<li><b>" + html::escape(v.name) + "</b>: " + html::escape(v.warning) + "</li>";
    if (v.holes) {
      holes += "<li><b>" + html::escape(v.name) + "</b> misses " + std::to_string(v.holes) +
               " points of the merged front with ";
      for (std::size_t i = 0; i < v.holes_range.size() && i < pc.objectives.size(); ++i)
        holes += std::string(i ? (i + 1 == v.holes_range.size() ? " and " : ", ") : "") +
                 html::escape(pc.objectives[i].metric) + " between " +
                 fmtg(v.holes_range[i].first, 6) + " and " + fmtg(v.holes_range[i].second, 6);
      holes += std::isfinite(v.holes_distance)
                   ? " (up to " + fmtg(v.holes_distance, 3) + " from its nearest point).</li>"
                   : std::string(" (it has no front).</li>");
    }
  }
  h += "<tr><td class=\"l\"><b>merged front</b></td><td>" + std::to_string(evaluations) +
       "</td><td>-</td><td>-</td><td>" + std::to_string(fv.points.size()) + "</td><td>" +
       fmtg(fv.hv_merged, 8) + "</td><td>" + (fv.points.empty() ? "-" : "100%") +
       (reference
            ? "</td><td>" + (hv_share(fv.hv_merged, fv.hv_reference)
                                 ? fmtg(100 * *hv_share(fv.hv_merged, fv.hv_reference), 5) + "%"
                                 : std::string("-"))
            : std::string()) +
       "</td><td>-</td><td>" + gap_cell(fv.largest_gap) + "</td><td>-</td></tr>\n";
  h += "</table>\n";
  if (!fv.gap_normalization.empty())
    h += "<p>Largest gap: the largest distance between neighbouring front points" +
         std::string(pc.objectives.size() == 2
                         ? " (sorted by " + html::escape(pc.objectives[0].metric) + ")"
                         : " (each point's distance to its nearest other point, the largest)") +
         ", in objectives normalized by the " +
         (fv.gap_normalization == "reference_front" ? "reference" : "merged") +
         " front's ideal and nadir (0 to 1 over its range).</p>\n";
  if (!holes.empty())
    h += "<p class=\"bad\"><b>Holes:</b> these methods' fronts miss stretches of the merged "
         "front that other methods fill (merged-front points farther than " +
         fmtg(fv.hole_threshold, 3) +
         " from every point of the method's front, normalized):</p><ul>" + holes + "</ul>\n";
  if (!warnings.empty())
    h += "<p class=\"bad\"><b>Warning:</b> these methods' fronts are not results, and their "
         "share of the merged front's hypervolume is not shown:</p><ul>" +
         warnings + "</ul>\n";
  return h;
}

/// The reference point and the merged front's hypervolume; what each method is.
std::string hypervolume_paragraph(const ParetoFrontView& fv) {
  std::string h;
  if (fv.reference.empty()) {
    h += "<p>No hypervolume: no method found a feasible design, so there is no reference point. "
         "nnc:";
  } else {
    h += "<p>Hypervolume against the reference point (";
    for (std::size_t i = 0; i < fv.reference.size(); ++i)
      h += (i ? ", " : "") + fmtg(fv.reference[i], 8);
    h += ", " + html::escape(fv.reference_source) +
         "), the same for every method; merged front: " + fmtg(fv.hv_merged, 8) + ". ";
    if (fv.hv_reference > 0)
      h += "The reference front (" + std::to_string(fv.reference_front_points) + " points, " +
           html::escape(fv.reference_front_file) +
           ", made once with many more evaluations) has a hypervolume of " +
           fmtg(fv.hv_reference, 8) + ": the merged front reaches <b>" +
           fmtg(100 * hv_share(fv.hv_merged, fv.hv_reference).value_or(0), 5) + "%</b> of it. ";
    if (!fv.reference_warning.empty())
      h +=
          "<span class=\"bad\"><b>Warning:</b> " + html::escape(fv.reference_warning) + ".</span> ";
    h += "nnc:";
  }
  h += " normalized normal constraint (Messac 2003); epsilon_constraint: the first objective "
       "minimized "
       "with the others bounded on an even grid; weighted_sum: cannot reach non-convex parts of a "
       "front; nsga2: "
       "pagmo's NSGA-II, constraints by a death penalty (an infeasible design scores 1e10 in every "
       "objective).</p>\n";
  return h;
}

/// Whether the study bounds link_clearance_deg from below (then every front design meets it).
bool bounds_clearance(const ParetoConfig& pc) {
  for (const auto& c : pc.constraints)
    if (c.metric == "link_clearance_deg" && c.min) return true;
  return false;
}

/// The front in objectives a and b: each method's points, the merged front, the design block,
/// the designs that dominate it and the knee.
std::string front_figure(Gnuplot& gp, const ParetoConfig& pc,
                         const std::vector<ParetoMethodView>& views, const ParetoFrontView& fv,
                         double width_deg, std::size_t a, std::size_t b) {
  const char* colors[6] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::string s =
      "set title " +
      gp_quote("Front: " + pc.objectives[a].metric + " against " + pc.objectives[b].metric) +
      "\nset xlabel " + gp_quote(pc.objectives[a].metric) + "\nset ylabel " +
      gp_quote(pc.objectives[b].metric) + "\nset grid\nset key outside right top\nplot ";
  bool first = true;
  for (std::size_t k = 0; k < views.size(); ++k) {
    std::string d;
    for (const auto& p : views[k].front) d += fmt17(p[a]) + " " + fmt17(p[b]) + "\n";
    if (d.empty()) continue;
    const std::string f = gp.data("m" + std::to_string(k) + ".dat", d);
    s += std::string(first ? "" : ", ") + gp_quote(f) +
         " using 1:2 with points pt 7 ps 0.7 lc rgb '" + colors[k % 6] + "' title " +
         gp_quote(views[k].name);
    first = false;
  }
  std::string dm, dd, dk;
  for (std::size_t k = 0; k < fv.points.size(); ++k)
    dm += fmt17(fv.points[k][a]) + " " + fmt17(fv.points[k][b]) + "\n";
  for (std::size_t k : fv.dominating)
    dd += fmt17(fv.points[k][a]) + " " + fmt17(fv.points[k][b]) + "\n";
  if (fv.knee >= 0)
    dk = fmt17(fv.points[static_cast<std::size_t>(fv.knee)][a]) + " " +
         fmt17(fv.points[static_cast<std::size_t>(fv.knee)][b]) + "\n";
  s += ", " + gp_quote(gp.data("merged.dat", dm)) +
       " using 1:2 with lines lw 1 lc rgb '#888888' title 'merged front'";
  if (!dd.empty())
    s += ", " + gp_quote(gp.data("dom.dat", dd)) +
         " using 1:2 with points pt 6 ps 1.6 lc rgb '#000000' title 'dominate the design block'";
  if (!dk.empty())
    s += ", " + gp_quote(gp.data("knee.dat", dk)) +
         " using 1:2 with points pt 13 ps 2.2 lc rgb '#ff7f0e' title 'knee'";
  if (!fv.baseline.empty())
    s += ", " +
         gp_quote(gp.data("base.dat", fmt17(fv.baseline[a]) + " " + fmt17(fv.baseline[b]) + "\n")) +
         " using 1:2 with points pt 3 ps 2.5 lc rgb '#000000' title 'design block'";
  // Front designs whose links come closer than the report's width (unconstrained clearance).
  std::string dc;
  if (!bounds_clearance(pc))
    for (std::size_t k = 0; k < fv.points.size() && k < fv.clearance_deg.size(); ++k)
      if (fv.clearance_deg[k] < width_deg)
        dc += fmt17(fv.points[k][a]) + " " + fmt17(fv.points[k][b]) + "\n";
  if (!dc.empty())
    s += ", " + gp_quote(gp.data("collide.dat", dc)) +
         " using 1:2 with points pt 2 ps 1.3 lw 2 lc rgb '#e00000' title " +
         gp_quote("links closer than " + fmtg(width_deg) + " deg");
  // The front without the compared constraints: the designs that break them, and those that
  // meet them (which the constrained front must then match or dominate).
  std::string caption =
      "Each method's non-dominated designs, the merged front, the design block's design, the "
      "front designs that dominate it, and the knee";
  if (fv.comparison) {
    const ParetoComparisonView& c = *fv.comparison;
    std::string dv, dmeet;
    for (std::size_t k = 0; k < c.points.size(); ++k)
      (c.meets[k] ? dmeet : dv) += fmt17(c.points[k][a]) + " " + fmt17(c.points[k][b]) + "\n";
    std::string dropped;
    for (const auto& d : c.dropped) dropped += (dropped.empty() ? "" : ", ") + d;
    if (!dv.empty())
      s += ", " + gp_quote(gp.data("without_breaks.dat", dv)) +
           " using 1:2 with points pt 6 ps 0.8 lc rgb '#aaaaaa' title " +
           gp_quote("front without " + dropped + ": breaks it");
    if (!dmeet.empty())
      s += ", " + gp_quote(gp.data("without_meets.dat", dmeet)) +
           " using 1:2 with points pt 8 ps 0.8 lc rgb '#555555' title " +
           gp_quote("front without " + dropped + ": meets it");
    caption += "; grey: the front of the same methods without " + html::escape(dropped);
  }
  if (!dc.empty())
    caption += "; red crosses: front designs whose links come closer than " + fmtg(width_deg) +
               " deg (report.clearance_width_deg)";
  return html::figure(gp.svg_later(s, 800, 480), caption + ".");
}

/// The torques of the design block, the knee and the best design of each objective.
std::string torque_figures(Gnuplot& gp, const StudyConfig& cfg, const optim::ProblemSpec& spec,
                           const ParetoFrontView& fv) {
  const ParetoConfig& pc = *cfg.pareto;
  const std::size_t m = pc.objectives.size();
  std::vector<std::pair<std::string, std::vector<double>>> picks;
  picks.push_back({"design block", spec.start()});
  if (fv.knee >= 0) picks.push_back({"knee", fv.x[static_cast<std::size_t>(fv.knee)]});
  for (std::size_t i = 0; i < m; ++i) {
    std::size_t b = 0;
    for (std::size_t k = 1; k < fv.points.size(); ++k) {
      const bool better = pc.objectives[i].maximize ? fv.points[k][i] > fv.points[b][i]
                                                    : fv.points[k][i] < fv.points[b][i];
      if (better) b = k;
    }
    picks.push_back({"best " + pc.objectives[i].metric, fv.x[b]});
  }
  std::string h = "<h2>Torques of the design block, the knee and the extremes</h2>\n";
  for (std::size_t k = 0; k < picks.size(); ++k) {
    DesignParams d = cfg.design;
    for (std::size_t j = 0; j < spec.variables.size(); ++j)
      set_design_key(d, spec.variables[j].key, picks[k].second[j]);
    const EvaluateResult r = evaluate_design(cfg, d, false);
    if (r.series.t.empty()) continue;
    const std::string f = gp.data("t" + std::to_string(k) + ".dat", series_data(r.series));
    std::string params;
    for (std::size_t j = 0; j < spec.variables.size(); ++j)
      params += (j ? ", " : "") + spec.variables[j].key + " = " + fmtg(picks[k].second[j], 6);
    h += html::figure(
        line_plot(gp, f, "Actuator torques and gravity terms: " + picks[k].first, "torque (N m)", 5,
                  "tau", 14, "tau_grav"),
        html::escape(picks[k].first + ": " + params) +
            (r.ev.stopped ? std::string(" (not drawn to the end: the study was stopped)")
             : r.ev.feasible
                 ? std::string()
                 : " (infeasible: " + html::escape(r.ev.infeasibility.message()) + ")"));
  }
  return h;
}

/// The front designs whose links come closer than the report's link width, when the study does
/// not bound the clearance: a paragraph that says how many and which.
std::string clearance_paragraph(const StudyConfig& cfg, const ParetoFrontView& fv) {
  const ParetoConfig& pc = *cfg.pareto;
  if (bounds_clearance(pc) || fv.points.empty()) return "";
  std::size_t below = 0, crossing = 0;
  for (double c : fv.clearance_deg) {
    below += c < cfg.clearance_width_deg ? 1 : 0;
    crossing += c == 0 ? 1 : 0;
  }
  const std::string layers = to_string(cfg.design.link_layers);
  if (below == 0)
    return "<p>Every front design keeps its links at least " + fmtg(cfg.clearance_width_deg) +
           " deg apart (report.clearance_width_deg; " + layers + " link layers) all along the " +
           "trajectory.</p>\n";
  return "<p class=\"bad\">" + std::to_string(below) + " of the " +
         std::to_string(fv.points.size()) + " front designs bring two links closer than " +
         fmtg(cfg.clearance_width_deg) + " deg (report.clearance_width_deg; " + layers +
         " link layers)" +
         (crossing ? ", " + std::to_string(crossing) +
                         " of them with links passing through each "
                         "other"
                   : std::string()) +
         ": links of that width would collide. They are marked in the table; bound "
         "link_clearance_deg in the study's constraints to keep them out.</p>\n";
}

/// Every design of the front: objectives, variables, method, whether knee or dominating.
std::string front_table(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                        const ParetoFrontView& fv) {
  const ParetoConfig& pc = *cfg.pareto;
  const bool mark = !bounds_clearance(pc);
  std::string h = "<h2>The front</h2>\n" + clearance_paragraph(cfg, fv) + "<table><tr><th>#</th>";
  for (const auto& o : pc.objectives) h += "<th>" + o.metric + "</th>";
  for (const auto& v : spec.variables) h += "<th>" + v.key + "</th>";
  h += "<th>link_clearance_deg</th><th class=\"l\">method</th><th class=\"l\">note</th></tr>\n";
  for (std::size_t k = 0; k < fv.points.size(); ++k) {
    const double c = k < fv.clearance_deg.size() ? fv.clearance_deg[k] : NAN;
    const bool collides = mark && c < cfg.clearance_width_deg;
    h += collides ? "<tr class=\"bad\"><td>" : "<tr><td>";
    h += std::to_string(k) + "</td>";
    for (double v : fv.points[k]) h += "<td>" + fmtg(v, 8) + "</td>";
    for (double v : fv.x[k]) h += "<td>" + fmtg(v, 6) + "</td>";
    h += "<td>" + fmtg(c, 6) + "</td>";
    std::string note = static_cast<long>(k) == fv.knee ? "knee" : "";
    if (collides)
      note += std::string(note.empty() ? "" : ", ") +
              (c == 0 ? "links pass through each other" : "links closer than the width");
    if (std::find(fv.dominating.begin(), fv.dominating.end(), k) != fv.dominating.end())
      note += std::string(note.empty() ? "" : ", ") + "dominates the design block";
    h += "<td class=\"l\">" + fv.method[k] + "</td><td class=\"l\">" + note + "</td></tr>\n";
  }
  return h + "</table>\n";
}

/// study.compare_without: what the dropped constraints cost, in numbers.
std::string comparison_section(const ParetoConfig& pc, const ParetoFrontView& fv) {
  if (!fv.comparison) return "";
  const ParetoComparisonView& c = *fv.comparison;
  std::string dropped;
  for (const auto& d : c.dropped) dropped += (dropped.empty() ? "" : ", ") + d;
  std::size_t meeting = 0;
  for (bool b : c.meets) meeting += b ? 1 : 0;
  const std::size_t breaking = c.points.size() - meeting;
  std::string h =
      "<h2>Without " + html::escape(dropped) + "</h2>\n<p>The same methods, run again (" +
      std::to_string(c.evaluations) + " evaluations, " + fmtg(c.seconds, 4) +
      " s) with the problem's other constraints but without <b>" + html::escape(dropped) +
      "</b>, find a front of " + std::to_string(c.points.size()) + " designs; " +
      std::to_string(breaking) + " of them (" +
      fmtg(c.points.empty()
               ? 0.0
               : 100.0 * static_cast<double>(breaking) / static_cast<double>(c.points.size()),
           3) +
      "%) break it, so a study without it would offer them as optima. ";
  if (!c.reference.empty() && c.hv_without > 0) {
    h += "Against one reference point (";
    for (std::size_t i = 0; i < c.reference.size(); ++i)
      h += (i ? ", " : "") + fmtg(c.reference[i], 6);
    h += ", " + c.reference_source + ") the front with it has a hypervolume of " +
         fmtg(c.hv_with, 6) + ", " + fmtg(100 * c.hv_with / c.hv_without, 4) + "% of the " +
         fmtg(c.hv_without, 6) + " without it.";
  }
  h += "</p>\n";
  if (!c.warnings.empty()) {
    h += "<p class=\"bad\">Methods of the second run whose front is not to be trusted: ";
    for (std::size_t k = 0; k < c.warnings.size(); ++k)
      h += (k ? "; " : "") + html::escape(c.warnings[k]);
    h += ".</p>\n";
  }
  h += "<table><tr><th class=\"l\">best of each objective</th><th>with</th><th>without</th>"
       "<th>worse with it by</th></tr>\n";
  for (std::size_t i = 0; i < pc.objectives.size() && i < c.best_with.size(); ++i) {
    const double w = c.best_with[i], o = c.best_without[i];
    h += "<tr><td class=\"l\">" + std::string(pc.objectives[i].maximize ? "max " : "min ") +
         pc.objectives[i].metric + "</td><td>" + fmtg(w, 6) + "</td><td>" + fmtg(o, 6) +
         "</td><td>" +
         (o != 0 ? fmtg(100 * (pc.objectives[i].maximize ? o - w : w - o) / std::abs(o), 3) + "%"
                 : std::string("-")) +
         "</td></tr>\n";
  }
  h += "</table>\n";
  if (!c.levels.empty()) {
    const auto& a = pc.objectives[0];
    const auto& b = pc.objectives[1];
    h += "<p>Along the front: the best " + a.metric + " among the designs with " + b.metric +
         (b.maximize ? " at least" : " at most") +
         " each level (five levels over the constrained front's range).</p>\n"
         "<table><tr><th>" +
         b.metric + (b.maximize ? " &gt;=" : " &lt;=") + "</th><th>" + a.metric + " with</th><th>" +
         a.metric + " without</th><th>worse with it by</th></tr>\n";
    for (const auto& l : c.levels)
      h += "<tr><td>" + fmtg(l.level, 6) + "</td><td>" + fmtg(l.with, 6) + "</td><td>" +
           fmtg(l.without, 6) + "</td><td>" +
           (std::isfinite(l.with) && std::isfinite(l.without) && l.without != 0
                ? fmtg(100 * (a.maximize ? l.without - l.with : l.with - l.without) /
                           std::abs(l.without),
                       3) +
                      "%"
                : std::string("-")) +
           "</td></tr>\n";
    h += "</table>\n";
  }
  return h;
}

}  // namespace

std::string pareto_report(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                          std::size_t methods,
                          const std::function<ParetoMethodView(std::size_t)>& method,
                          const ParetoFrontView& fv, const StoreView& sv) {
  const ParetoConfig& pc = *cfg.pareto;
  const std::size_t m = pc.objectives.size();
  std::vector<ParetoMethodView> views;
  for (std::size_t k = 0; k < methods; ++k) views.push_back(method(k));
  std::string h =
      html::head("spmopt report: " + cfg.name + (sv.partial.empty() ? "" : " (partial)"));
  h += "<h1>" + html::escape(cfg.name) + ": Pareto front</h1>\n" + partial_banner(sv);
  h += problem_paragraph(pc, spec, fv);
  h += methods_section(pc, views, fv);
  h += hypervolume_paragraph(fv);
  h += pareto_explore_section(cfg, spec, fv, cfg.threads);
  if (Gnuplot::available() && !fv.points.empty()) {
    Gnuplot gp;
    std::vector<std::pair<std::size_t, std::size_t>> pairs = {{0, 1}};
    if (m == 3) pairs = {{0, 1}, {0, 2}, {1, 2}};
    for (const auto& [a, b] : pairs)
      h += front_figure(gp, pc, views, fv, cfg.clearance_width_deg, a, b);
    h += torque_figures(gp, cfg, spec, fv);
    h = gp.draw_pending(std::move(h), plot_jobs(cfg.threads));
  }
  h += comparison_section(pc, fv);
  h += front_table(cfg, spec, fv) + store_section(sv);
  return h + html::footer(cfg);
}

}  // namespace spm::studies
