#include "spm/studies/html.hpp"

#include <numbers>

#include "spm/metric_table.hpp"
#include "spm/studies/output.hpp"

namespace spm::studies::html {

namespace {

constexpr double kRad2Deg = 180.0 / std::numbers::pi;

std::string css() {
  return "<style>body{font-family:Helvetica,Arial,sans-serif;max-width:1000px;margin:2em "
         "auto;color:#222;"
         "line-height:1.45}table{border-collapse:collapse;margin:0.6em 0}td,th{border:1px solid "
         "#ccc;padding:3px 8px;"
         "text-align:right}th{background:#f2f2f2}td.l,th.l{text-align:left}figure{margin:1.2em "
         "0}figcaption{"
         "font-size:0.92em;color:#444}pre{background:#f7f7f7;padding:0.8em;overflow:auto;font-size:"
         "0.85em}"
         ".bad{color:#b00;font-weight:bold}.ok{color:#070;font-weight:bold}.note{background:#"
         "fff8e0;padding:0.5em "
         "0.8em;border-left:4px solid #e0b000}svg{max-width:100%;height:auto}</style>";
}

}  // namespace

std::string escape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string head(const std::string& title) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" +
         escape(title) + "</title>" + css() + "</head><body>\n";
}

std::string figure(const std::string& svg, const std::string& caption) {
  if (svg.empty()) return "";
  return "<figure>" + svg + "<figcaption>" + caption + "</figcaption></figure>\n";
}

std::string tr(const std::string& a, const std::string& b, const std::string& c) {
  return "<tr><td class=\"l\">" + a + "</td><td>" + b + "</td><td class=\"l\">" + c +
         "</td></tr>\n";
}

std::string design_table(const Model& model) {
  const auto& p = model.params();
  std::string h =
      "<table><tr><th class=\"l\">parameter</th><th>value</th><th class=\"l\">unit</th></tr>\n";
  h += tr("alpha1 (proximal arc)", fmtg(p.alpha1 * kRad2Deg, 10), "deg");
  h += tr("alpha2 (distal arc)", fmtg(p.alpha2 * kRad2Deg, 10), "deg");
  h += tr("beta (base cone half-angle)", fmtg(p.beta * kRad2Deg, 10), "deg");
  h += tr("gamma (platform cone half-angle)", fmtg(p.gamma * kRad2Deg, 10), "deg");
  h += tr("radius R", fmtg(p.radius, 10), "m");
  h += tr("proximal link density", fmtg(p.rho1, 10), "kg/m");
  h += tr("distal link density", fmtg(p.rho2, 10), "kg/m");
  h += tr("platform density", fmtg(p.rhoP, 10), "kg/m^3");
  h += tr("gravity", fmtg(p.gravity[0]) + ", " + fmtg(p.gravity[1]) + ", " + fmtg(p.gravity[2]),
          "m/s^2");
  h += tr("working modes",
          std::to_string(p.mode[0]) + ", " + std::to_string(p.mode[1]) + ", " +
              std::to_string(p.mode[2]),
          "sign((u x w) . v)");
  if (p.payload_mass > 0 || !p.payload_inertia.isZero()) {
    const auto& c = p.payload_com;
    const auto& I = p.payload_inertia;
    h += tr("payload mass", fmtg(p.payload_mass, 10), "kg");
    h += tr("payload centre of mass (platform frame)",
            fmtg(c[0]) + ", " + fmtg(c[1]) + ", " + fmtg(c[2]), "m");
    h += tr("payload inertia about its centre (xx, yy, zz; xy, xz, yz)",
            fmtg(I(0, 0)) + ", " + fmtg(I(1, 1)) + ", " + fmtg(I(2, 2)) + "; " + fmtg(I(0, 1)) +
                ", " + fmtg(I(0, 2)) + ", " + fmtg(I(1, 2)),
            "kg m^2");
  } else {
    h += tr("payload", "none", "");
  }
  const auto& Ia = p.actuator_inertia;
  h += tr("actuator inertia at the joints", fmtg(Ia[0]) + ", " + fmtg(Ia[1]) + ", " + fmtg(Ia[2]),
          "kg m^2");
  h += tr("link layers", to_string(p.link_layers),
          p.link_layers == LinkLayers::Single ? "all links on one sphere"
                                              : "distal links on a larger sphere");
  h += tr("mass of one proximal link", fmtg(model.proximal.mass, 8), "kg");
  h += tr("mass of one distal link", fmtg(model.distal.mass, 8), "kg");
  h += tr("platform mass", fmtg(model.platform_mass, 8), "kg");
  h += tr("moving mass (3 legs + platform + payload)", fmtg(model.moving_mass, 8), "kg");
  h += tr("platform inertia about O (I11 = I22, I33)",
          fmtg(model.platform_inertia[0], 8) + ", " + fmtg(model.platform_inertia[2], 8), "kg m^2");
  return h + "</table>\n";
}

std::string metrics_table(const Metrics& m, const std::optional<WorkspaceResult>& ws) {
  std::string h =
      "<table><tr><th class=\"l\">metric</th><th>value</th><th class=\"l\">unit</th><th "
      "class=\"l\">what it is</th></tr>\n";
  const WorkspaceResult* w = ws ? &*ws : nullptr;
  for (const MetricDef& d : metric_table()) {
    if (!metric_defined(d, m, w)) continue;
    std::string v;
    for (int i = 0; i < components(d); ++i)
      v += (i ? ", " : "") + fmtg(metric_component(d, m, w, i), d.digits + 2);
    h += "<tr><td class=\"l\">" + std::string(d.name) + "</td><td>" + v + "</td><td class=\"l\">" +
         std::string(d.unit) + "</td><td class=\"l\">" + escape(std::string(d.what)) +
         "</td></tr>\n";
  }
  return h + "</table>\n";
}

std::string footer(const StudyConfig& cfg) {
  std::string w;
  if (!cfg.warnings.empty()) {
    w = "<h2>Warnings on the config</h2>\n<p>Values that are almost always a unit mistake (not "
        "refused):</p><ul>";
    for (const auto& i : cfg.warnings)
      w += "<li><code>" + escape(i.path) + "</code>: " + escape(i.message) + "</li>";
    w += "</ul>\n";
  }
  return w + "<h2>Configuration (resolved)</h2>\n<p>Tool: spmopt " SPM_VERSION ". Config file: " +
         escape(cfg.config_path) +
         ". Seed: none (the study has no random element; workspace samples are a "
         "Halton sequence).</p>\n<pre>" +
         escape(cfg.resolved.dump(2)) + "</pre>\n</body></html>\n";
}

}  // namespace spm::studies::html
