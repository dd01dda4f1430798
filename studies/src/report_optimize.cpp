#include <cmath>
#include <limits>

#include "spm/studies/html.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/report.hpp"

// report.html of an optimize study.

namespace spm::studies {

using json = nlohmann::json;

namespace {

/// Columns first_col.. (ncols of them) of the best design (solid) and the design block (dashed).
std::string pair_plot(Gnuplot& gp, const std::string& fa, const std::string& fb,
                      const std::string& title, const std::string& ylabel, int first_col, int ncols,
                      const std::string& name) {
  std::string s = "set title " + gp_quote(title) + "\nset xlabel 'time t (s)'\nset ylabel " +
                  gp_quote(ylabel) + "\nset grid\nset key outside right top\nplot ";
  for (int i = 0; i < ncols; ++i) {
    const std::string n = ncols > 1 ? std::to_string(i + 1) : "";
    s += (i ? ", " : "") + gp_quote(fb) + " using 1:" + std::to_string(first_col + i) +
         " with lines lw 2 lc rgb '" + kJointColors[i] + "' title " + gp_quote(name + n + " best");
    s += ", " + gp_quote(fa) + " using 1:" + std::to_string(first_col + i) +
         " with lines lw 1.5 dt 2 lc rgb '" + kJointColors[i] + "' title " +
         gp_quote(name + n + " design block");
  }
  return gp.svg_later(s);
}

/// A value in a table: 8 digits, a dash where undefined.
std::string v(double x) { return std::isfinite(x) ? fmtg(x, 8) : std::string("&ndash;"); }

/// What was optimized, how, and how it went; the formulation.
std::string problem_section(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                            const optim::OptimizeResult& r) {
  const OptimizeConfig& oc = *cfg.optimize;
  std::size_t failed = 0;
  for (const auto& s : r.starts) failed += s.failed ? 1 : 0;
  std::string h = "<p>" + std::string(oc.maximize ? "Maximize " : "Minimize ") + "<b>" +
                  oc.objective + "</b> over ";
  for (std::size_t j = 0; j < spec.variables.size(); ++j)
    h += (j ? ", " : "") + spec.variables[j].key + " in [" + fmtg(spec.variables[j].lo) + ", " +
         fmtg(spec.variables[j].hi) + "]";
  h += ", with " + oc.solver.algorithm + " from " + plural(r.starts.size(), "start") +
       " (the design block's point first, the others quasi-random from seed " +
       std::to_string(oc.seed) + "), at most " +
       plural(static_cast<std::size_t>(oc.solver.max_evals), "evaluation") +
       " each: " + plural(r.evaluations, "evaluation") + " of the model in " + fmtg(r.seconds, 4) +
       " s on " + plural(static_cast<std::size_t>(r.threads), "thread") + "; " +
       std::to_string(failed) +
       " of the starts failed (a solver error, a NaN or infinite "
       "value, or no feasible design reached).</p>\n";
  h += "<p>Formulation: <b>" + std::string(to_string(r.formulation)) + "</b>. " +
       (r.formulation == optim::Formulation::Epigraph
            ? "The algorithm uses exact gradients (forward-mode automatic differentiation through "
              "the model). Metrics "
              "that are a maximum or minimum over the samples (peak torque, condition-number "
              "extremes, margins) are "
              "not smooth: they enter in epigraph form, one constraint per sample and joint (or "
              "leg), e.g. min t "
              "s.t. tau_ik^2 &lt;= t^2."
            : "The algorithm is derivative-free and sees the metrics themselves.") +
       " Infeasible designs (no inverse-kinematics root, a singularity on the path) are never "
       "given to a solver as "
       "a number: Ipopt is told the point cannot be evaluated and backs off; NLopt gets a finite "
       "penalty and "
       "violated constraints. Objective scaled by its value at the design block's point.</p>\n";
  return h;
}

/// The best design's objective against the design block's, or that none was found.
std::string best_section(const StudyConfig& cfg, const optim::OptimizeResult& r) {
  const OptimizeConfig& oc = *cfg.optimize;
  if (!r.found) return "<p class=\"bad\">No feasible design was found.</p>\n";
  std::string imp;
  if (r.reference.feasible && r.reference.objective != 0) {
    const double rel = (oc.maximize ? r.best.objective - r.reference.objective
                                    : r.reference.objective - r.best.objective) /
                       std::abs(r.reference.objective);
    imp = " (" + fmtg(100 * rel, 4) + "% " + (rel >= 0 ? "better" : "worse") +
          " than the design block's " + fmtg(r.reference.objective, 8) + ")";
  } else {
    imp = r.reference.design_feasible ? " (the design block's point violates the constraints)"
                                      : " (the design block's point cannot follow the trajectory)";
  }
  return "<p class=\"ok\">Best: " + oc.objective + " = " + fmtg(r.best.objective, 10) + imp +
         ", found by start " + std::to_string(r.best_start) + " at its evaluation " +
         std::to_string(r.best_eval) + ".</p>\n";
}

/// The best design's parameters and metrics beside the design block's.
std::string side_by_side(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                         const optim::OptimizeResult& r) {
  const OptimizeConfig& oc = *cfg.optimize;
  // Parameters side by side
  std::string h =
      "<h2>Best design beside the design block</h2>\n<table><tr><th "
      "class=\"l\">key</th><th>design block</th>"
      "<th>best</th><th>bounds</th></tr>\n";
  const json& block = cfg.resolved["design"];
  const json bestblock = r.found ? design_block(cfg, r.best.x) : block;
  for (auto it = block.begin(); it != block.end(); ++it) {
    std::string bounds = "fixed";
    for (const auto& var : spec.variables)
      if (var.key == it.key()) bounds = "[" + fmtg(var.lo) + ", " + fmtg(var.hi) + "]";
    h += "<tr><td class=\"l\">" + it.key() + "</td><td>" + html::escape(it.value().dump()) +
         "</td><td>" + html::escape(bestblock[it.key()].dump()) + "</td><td>" + bounds +
         "</td></tr>\n";
  }
  h += "</table>\n";
  // Metrics side by side
  h += "<table><tr><th class=\"l\">metric</th><th>design block</th><th>best</th></tr>\n";
  for (const MetricDef* mi : optim::optimizable_metrics()) {
    if (mi->needs_workspace && !spec.orientations) continue;
    const double a = r.reference.design_feasible
                         ? metric_value(mi->name, r.reference.metrics, r.reference.workspace)
                         : NAN;
    const double b = r.found ? metric_value(mi->name, r.best.metrics, r.best.workspace) : NAN;
    h += "<tr><td class=\"l\">" + std::string(mi->name) +
         (mi->name == oc.objective ? " (objective)" : "") + "</td><td>" + v(a) + "</td><td>" +
         v(b) + "</td></tr>\n";
  }
  h += "</table>\n";
  return h;
}

/// Each constraint's bounds, values, margin at the best design and whether it is active.
std::string constraints_section(const optim::ProblemSpec& spec, const optim::OptimizeResult& r) {
  if (spec.constraints.empty()) return "";
  std::string h =
      "<h2>Constraints</h2>\n<table><tr><th "
      "class=\"l\">metric</th><th>min</th><th>max</th><th>design block</th>"
      "<th>best</th><th>margin at best</th><th>active</th></tr>\n";
  for (std::size_t c = 0; c < spec.constraints.size(); ++c) {
    const optim::Bound& b = spec.constraints[c];
    const double a = r.reference.constraints.size() > c ? r.reference.constraints[c] : NAN;
    const double x = r.found ? r.best.constraints[c] : NAN;
    double margin = std::numeric_limits<double>::infinity();
    if (std::isfinite(x)) {
      if (b.min) margin = std::min(margin, (x - *b.min) / (*b.min != 0 ? std::abs(*b.min) : 1.0));
      if (b.max) margin = std::min(margin, (*b.max - x) / (*b.max != 0 ? std::abs(*b.max) : 1.0));
    }
    h += "<tr><td class=\"l\">" + b.metric + "</td><td>" + (b.min ? fmtg(*b.min) : "") +
         "</td><td>" + (b.max ? fmtg(*b.max) : "") + "</td><td>" + v(a) + "</td><td>" + v(x) +
         "</td><td>" + v(margin) + "</td><td>" +
         (std::isfinite(margin) && std::abs(margin) < 1e-3 ? "<b>active</b>" : "no") +
         "</td></tr>\n";
  }
  h += "</table>\n<p>Margin: relative distance to the nearest bound; a constraint is active when "
       "it is below 1e-3.</p>\n";
  return h;
}

/// Convergence of every start; the best design's torques beside the design block's.
std::string plots_section(const StudyConfig& cfg, const optim::OptimizeResult& r,
                          const EvaluateResult& ref, const EvaluateResult& best) {
  const OptimizeConfig& oc = *cfg.optimize;
  std::string h;
  Gnuplot gp;
  // Convergence: best feasible objective so far, per start.
  std::string conv;
  for (const auto& s : r.starts) {
    double bsf = NAN;
    for (std::size_t k = 0; k < s.history.size(); ++k) {
      const auto& p = s.history[k];
      if (p.feasible && (std::isnan(bsf) || (oc.maximize ? p.objective > bsf : p.objective < bsf)))
        bsf = p.objective;
      conv += std::to_string(k + 1) + ' ' + gp_num(bsf) + '\n';
    }
    conv += "\n\n";
  }
  const std::string fc = gp.data("convergence.dat", conv);
  h += "<h2>Convergence</h2>\n" +
       html::figure(
           gp.svg_later(
               "set title " + gp_quote("Best feasible " + oc.objective + " so far, per start") +
                   "\nset xlabel 'evaluation of the model (within the start)'\nset ylabel " +
                   gp_quote(oc.objective) +
                   "\nset logscale x\nset grid\nset key outside right top\nplot for [i=0:" +
                   std::to_string(r.starts.size() - 1) + "] " + gp_quote(fc) +
                   " index i using 1:2 with lines lw 1.5 title sprintf('start %d', i)",
               760, 420),
           "Each start's best feasible objective after each evaluation (gaps: no feasible point "
           "yet).");
  if (!ref.series.t.empty() && !best.series.t.empty()) {
    const std::string fa = gp.data("ref.dat", series_data(ref.series)),
                      fb = gp.data("best.dat", series_data(best.series));
    h += "<h2>Torques and conditioning: best (solid) and design block (dashed)</h2>\n";
    h += html::figure(pair_plot(gp, fa, fb, "Actuator torques", "tau (N m)", 5, 3, "tau"),
                      "Total actuator torques.");
    h += html::figure(pair_plot(gp, fa, fb, "Gravity term", "tau_grav (N m)", 14, 3, "tau_grav"),
                      "Gravity terms.");
    h += html::figure(pair_plot(gp, fa, fb, "Condition number of J", "kappa(J)", 17, 1, "kappa"),
                      "Condition number.");
  }
  return gp.draw_pending(std::move(h), std::max(1, r.threads));
}

/// Every start: status, evaluations, time, where it ended.
std::string starts_table(const optim::OptimizeResult& r) {
  std::string h =
      "<h2>Starts</h2>\n<table><tr><th>start</th><th>seed</th><th class=\"l\">status "
      "(solver)</th><th>evaluations</th>"
      "<th>gradients</th><th>time (s)</th><th>end objective</th><th>end feasible</th><th "
      "class=\"l\">end point</th></tr>\n";
  for (const auto& s : r.starts) {
    std::string pt;
    for (std::size_t j = 0; j < s.x_end.size(); ++j) pt += (j ? ", " : "") + fmtg(s.x_end[j], 6);
    h += "<tr><td>" + std::to_string(s.index) + "</td><td>" + std::to_string(s.seed) +
         "</td><td class=\"l\">" + html::escape(s.solve.status) +
         (s.failed ? " <span class=\"bad\">failed</span>" : "") + " (" +
         html::escape(s.solve.used) + ")" + (s.error.empty() ? "" : ": " + html::escape(s.error)) +
         "</td><td>" + std::to_string(s.history.size()) + "</td><td>" +
         std::to_string(s.solve.gradient_evals) + "</td><td>" + fmtg(s.solve.seconds, 3) +
         "</td><td>" + (s.end.design_feasible ? fmtg(s.end.objective, 8) : "infeasible") +
         "</td><td>" + (s.end.feasible ? "yes" : "no") + "</td><td class=\"l\">" + pt +
         "</td></tr>\n";
  }
  return h + "</table>\n";
}

}  // namespace

std::string optimize_report(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                            const optim::OptimizeResult& r, const EvaluateResult& ref,
                            const EvaluateResult& best, const StoreView& sv) {
  std::string h =
      html::head("spmopt report: " + cfg.name + (sv.partial.empty() ? "" : " (partial)"));
  h += "<h1>" + html::escape(cfg.name) + ": design optimization</h1>\n" + partial_banner(sv);
  h += problem_section(cfg, spec, r) + best_section(cfg, r) + side_by_side(cfg, spec, r) +
       constraints_section(spec, r);
  if (Gnuplot::available()) h += plots_section(cfg, r, ref, best);
  h += starts_table(r) + store_section(sv);
  return h + html::footer(cfg);
}

}  // namespace spm::studies
