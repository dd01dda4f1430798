#include "spm/studies/compare.hpp"

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "spm/metric_table.hpp"
#include "spm/optim/parallel.hpp"
#include "spm/studies/design_source.hpp"
#include "spm/studies/evaluate_study.hpp"
#include "spm/studies/explore.hpp"
#include "spm/studies/html.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;

namespace {

struct Compared {
  std::string source;
  DesignParams design;
  json block;
  EvaluateResult r;
};

/// A CSV cell: quoted when it holds a comma, a quote or a line break.
std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

/// The scalar metrics of a result by name (null where undefined: a split without samples).
json scalars(const EvaluateResult& r) {
  json out = json::object();
  const json m = metrics_json(r.ev.metrics, r.workspace);
  for (auto it = m.begin(); it != m.end(); ++it)
    if (it->is_number() || it->is_null()) out[it.key()] = *it;
  return out;
}

/// Every scalar metric name of any of the designs, in the first one's order.
std::vector<std::string> metric_names(const std::vector<EvaluateResult>& rs) {
  std::vector<std::string> names;
  for (const auto& r : rs) {
    const json s = scalars(r);
    for (auto it = s.begin(); it != s.end(); ++it)
      if (std::find(names.begin(), names.end(), it.key()) == names.end()) names.push_back(it.key());
  }
  return names;
}

/// Metric `name` of `r`, or nothing (undefined).
std::optional<double> metric_of(const EvaluateResult& r, const std::string& name) {
  const json s = scalars(r);
  if (!s.contains(name) || !s[name].is_number()) return std::nullopt;
  return s[name].get<double>();
}

std::string report(const StudyConfig& cfg, const std::vector<Compared>& cs) {
  std::string h = html::head("spmopt compare: " + cfg.name);
  h += "<h1>" + html::escape(cfg.name) + ": " + std::to_string(cs.size()) +
       " designs compared</h1>\n<p>Each design on the config's trajectory" +
       std::string(cfg.workspace ? " and workspace" : "") +
       "; the columns in the order given on the command line.</p>\n";
  // The design blocks' keys that differ, then every metric.
  h += "<h2>Designs</h2>\n<table><tr><th class=\"l\">key</th>";
  for (std::size_t k = 0; k < cs.size(); ++k)
    h += "<th>" + std::to_string(k + 1) + ": " + html::escape(cs[k].source) + "</th>";
  h += "</tr>\n";
  for (auto it = cs.front().block.begin(); it != cs.front().block.end(); ++it) {
    bool differ = false;
    for (const auto& c : cs) differ = differ || c.block[it.key()] != it.value();
    h += std::string(differ ? "<tr class=\"bad\">" : "<tr>") + "<td class=\"l\">" + it.key() +
         "</td>";
    for (const auto& c : cs) {
      const json& v = c.block[it.key()];
      h += "<td>" + html::escape(v.is_number() ? fmtg(v.get<double>(), 8) : v.dump()) + "</td>";
    }
    h += "</tr>\n";
  }
  h += "</table>\n<p class=\"note\">Highlighted: the keys that differ between the designs.</p>\n";
  h += "<h2>Metrics</h2>\n<table><tr><th class=\"l\">metric</th>";
  for (std::size_t k = 0; k < cs.size(); ++k) h += "<th>" + std::to_string(k + 1) + "</th>";
  h += "</tr>\n<tr><td class=\"l\">follows the trajectory</td>";
  for (const auto& c : cs)
    h += "<td>" +
         (c.r.ev.feasible ? std::string("yes")
                          : "no: " + html::escape(c.r.ev.infeasibility.message())) +
         "</td>";
  h += "</tr>\n";
  std::vector<EvaluateResult> rs;
  for (const auto& c : cs) rs.push_back(c.r);
  for (const std::string& n : metric_names(rs)) {
    h += "<tr><td class=\"l\">" + n + "</td>";
    for (const auto& c : cs) {
      const auto v = metric_of(c.r, n);
      h += "<td>" + (v ? fmtg(*v, 6) : std::string("-")) + "</td>";
    }
    h += "</tr>\n";
  }
  h += "</table>\n";
  if (Gnuplot::available()) {
    Gnuplot gp;
    h += "<h2>Torques, condition number and clearance</h2>\n";
    std::string figs;
    for (std::size_t k = 0; k < cs.size(); ++k) {
      const EvaluateResult& r = cs[k].r;
      if (r.series.t.empty()) continue;
      const std::string f = gp.data("c" + std::to_string(k) + ".dat", series_data(r.series));
      const std::string who = std::to_string(k + 1) + ": " + cs[k].source;
      figs += html::figure(
          line_plot(gp, f, "Actuator torques: " + who, "torque (N m)", 5, "tau", 14, "tau_grav"),
          html::escape(who));
    }
    // Every design's condition number and clearance on one plot each.
    std::string cond =
        "set title 'Condition number of J'\nset xlabel 'time t (s)'\nset ylabel "
        "'cond(J)'\nset grid\nset key outside right top\nplot ";
    std::string clear =
        "set title 'Link clearance'\nset xlabel 'time t (s)'\nset ylabel "
        "'link clearance (deg)'\nset grid\nset key outside right top\nplot ";
    bool any = false;
    for (std::size_t k = 0; k < cs.size(); ++k) {
      const TimeSeries& s = cs[k].r.series;
      if (s.t.empty()) continue;
      std::string dc, dl;
      for (std::size_t i = 0; i < s.t.size(); ++i) {
        dc += fmt17(s.t[i]) + ' ' + gp_num(s.cond[i]) + '\n';
        dl += fmt17(s.t[i]) + ' ' + gp_num(s.link_clearance_deg[i]) + '\n';
      }
      const std::string t = gp_quote(std::to_string(k + 1) + ": " + cs[k].source);
      cond += std::string(any ? ", " : "") +
              gp_quote(gp.data("cond" + std::to_string(k) + ".dat", dc)) +
              " using 1:2 with lines lw 2 title " + t;
      clear += std::string(any ? ", " : "") +
               gp_quote(gp.data("clear" + std::to_string(k) + ".dat", dl)) +
               " using 1:2 with lines lw 2 title " + t;
      any = true;
    }
    if (any) {
      figs += html::figure(gp.svg_later(cond + "\n"), "The condition number of each design.");
      figs += html::figure(gp.svg_later(clear + "\n"),
                           "The least angle between two links of "
                           "each design (SPEC.md section 9).");
    }
    h += gp.draw_pending(std::move(figs), plot_jobs(cfg.threads));
  }
  return h + html::footer(cfg);
}

}  // namespace

int run_compare(const StudyConfig& cfg, const std::vector<std::string>& sources,
                const std::string& out_dir, int threads, bool quiet, std::ostream& log) {
  std::vector<Compared> cs;
  for (const auto& src : sources) {
    Compared c;
    c.source = src;
    if (src == "config") {
      c.design = cfg.design;
    } else {
      json doc = cfg.resolved;
      doc["design"] = design_from_source(src, cfg.resolved["design"]);
      try {
        c.design = parse_config(doc, cfg.config_path, ".").design;
      } catch (const ConfigError& e) {
        std::vector<ConfigIssue> issues = e.issues();
        for (auto& i : issues) i.message += " (from " + src + ")";
        throw ConfigError(src, issues);
      }
    }
    c.block = design_to_json(c.design);
    cs.push_back(std::move(c));
  }
  par::in_arena(threads, [&] {
    par::for_each(cs.size(),
                  [&](std::size_t k) { cs[k].r = evaluate_design(cfg, cs[k].design, false); });
  });
  json designs = json::array();
  std::string csv = "design,source";
  std::vector<EvaluateResult> rs;
  for (const auto& c : cs) rs.push_back(c.r);
  const std::vector<std::string> names = metric_names(rs);
  for (auto it = cs.front().block.begin(); it != cs.front().block.end(); ++it)
    if (it->is_number()) csv += "," + it.key();
  csv += ",follows_trajectory,infeasible_reason";
  for (const auto& n : names) csv += "," + n;
  csv += "\n";
  for (std::size_t k = 0; k < cs.size(); ++k) {
    const Compared& c = cs[k];
    designs.push_back(
        {{"source", c.source},
         {"design", c.block},
         {"feasible", c.r.ev.feasible},
         {"infeasible", c.r.ev.feasible ? json(nullptr) : infeasible_json(c.r.ev.infeasibility)},
         {"metrics", metrics_json(c.r.ev.metrics, c.r.workspace)}});
    std::string row = std::to_string(k + 1) + "," + csv_cell(c.source);
    for (auto it = c.block.begin(); it != c.block.end(); ++it)
      if (it->is_number()) row += "," + fmt17(it->get<double>());
    row += std::string(",") + (c.r.ev.feasible ? "1" : "0") + "," +
           (c.r.ev.feasible ? std::string() : to_string(c.r.ev.infeasibility.reason));
    for (const auto& n : names) {
      const auto v = metric_of(c.r, n);
      row += "," + (v && c.r.ev.feasible ? fmt17(*v) : std::string());
    }
    csv += row + "\n";
  }
  const json out = {{"tool", tool_json()}, {"config", cfg.resolved}, {"designs", designs}};
  std::filesystem::create_directories(out_dir);
  const std::filesystem::path dir(out_dir);
  write_file_atomic((dir / "compare.json").string(), out.dump(2) + "\n");
  write_file_atomic((dir / "compare.csv").string(), csv);
  write_file_atomic((dir / "report.html").string(), report(cfg, cs));
  if (!quiet) {
    log << "spmopt " << SPM_VERSION << ": " << cfg.name << ": " << cs.size()
        << " designs compared\n";
    for (std::size_t k = 0; k < cs.size(); ++k) {
      const auto& m = cs[k].r.ev.metrics;
      log << "  " << k + 1 << ": " << cs[k].source << ": "
          << (cs[k].r.ev.feasible
                  ? "peak torque " + fmtg(m.peak_torque_Nm, 6) + " N m, RMS " +
                        fmtg(m.rms_torque_Nm, 6) + " N m, worst cond " + fmtg(m.max_cond, 6)
                  : "infeasible: " + cs[k].r.ev.infeasibility.message())
          << "\n";
    }
    log << "  report: " << (dir / "report.html").string() << "\n";
  }
  return 0;
}

}  // namespace spm::studies
