#include "spm/studies/explore.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "spm/kinematics.hpp"
#include "spm/optim/design_space.hpp"
#include "spm/optim/parallel.hpp"
#include "spm/studies/html.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/study_json.hpp"

namespace spm::studies {

using json = nlohmann::json;

const std::string& chartjs_source() {
  static const std::string src = [] {
    const char* env = std::getenv("SPM_CHARTJS");
    const std::string path = env && *env ? env : "/usr/share/javascript/chart.js/chart.min.js";
    std::ifstream f(path, std::ios::binary);
    if (!f) return std::string();
    std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    // Inlined in a <script>: a "</script" inside would end it (Chart.js has none).
    if (s.find("</script") != std::string::npos) return std::string();
    return s;
  }();
  return src;
}

namespace {

/// v to `digits` significant digits (the JSON then holds the short form): what a plot needs.
double sig(double v, int digits = 6) {
  if (!std::isfinite(v) || v == 0) return v;
  const double p =
      std::pow(10.0, digits - 1 - static_cast<int>(std::floor(std::log10(std::abs(v)))));
  return std::round(v * p) / p;
}

json num(double v, int digits = 6) {
  return std::isfinite(v) ? json(sig(v, digits)) : json(nullptr);
}

/// JSON text safe inside a <script> element.
std::string script_json(const json& j) {
  std::string s = j.dump();
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '<' && i + 1 < s.size() && s[i + 1] == '/') {
      out += "<\\/";
      ++i;
    } else {
      out += s[i];
    }
  }
  return out;
}

/// The mechanism at the home pose seen as the evaluate report draws it (gnuplot's view 62, 32):
/// each link's arc as 2D points, proximal links first; empty when the home pose has no root.
json mechanism_arcs(const Model& model) {
  Data d(model);
  if (inverse_kinematics(model, d, Eigen::Matrix3d::Identity()) != KinStatus::Ok)
    return json::array();
  const double rx = 62 * M_PI / 180, rz = 32 * M_PI / 180;
  auto project = [&](const Eigen::Vector3d& p) {
    // Rotate about z by rz, then tilt about x by rx; keep the screen's x and y.
    const double x = std::cos(rz) * p[0] - std::sin(rz) * p[1];
    const double y0 = std::sin(rz) * p[0] + std::cos(rz) * p[1];
    const double y = std::cos(rx) * y0 + std::sin(rx) * p[2];
    return json::array({sig(x, 3), sig(y, 3)});  // a 300-pixel drawing
  };
  const double R = model.params().radius;
  json arcs = json::array();
  for (int kind = 0; kind < 2; ++kind)
    for (int i = 0; i < 3; ++i) {
      json a = json::array();
      const Eigen::Vector3d p = kind == 0 ? model.u[i] : d.w[i];
      const Eigen::Vector3d q = kind == 0 ? d.w[i] : d.v[i];
      for (int k = 0; k <= 8; ++k) a.push_back(project(R * slerp(p, q, k / 8.0)));
      arcs.push_back(a);
    }
  json plat = json::array(), base = json::array();
  for (int i = 0; i <= 3; ++i) {
    plat.push_back(project(R * d.v[i % 3]));
    base.push_back(project(R * model.u[i % 3]));
  }
  arcs.push_back(plat);
  arcs.push_back(base);
  return arcs;
}

/// A front design's curves (downsampled), metrics and drawing.
json front_point(const StudyConfig& cfg, const optim::ProblemSpec& spec, const ParetoFrontView& fv,
                 std::size_t k, const std::vector<std::string>& metric_names) {
  const ParetoConfig& pc = *cfg.pareto;
  json p;
  p["k"] = k;
  p["method"] = k < fv.method.size() ? fv.method[k] : "";
  json f = json::array(), x = json::array();
  for (double v : fv.points[k]) f.push_back(num(v));
  for (double v : fv.x[k]) x.push_back(num(v));
  p["f"] = f;
  p["x"] = x;
  p["clearance"] = k < fv.clearance_deg.size() ? num(fv.clearance_deg[k]) : json(nullptr);
  p["knee"] = static_cast<long>(k) == fv.knee;
  optim::ProblemSpec s = spec;
  s.orientations.reset();  // the curves only
  TimeSeries series;
  const optim::PointEval e = optim::model_point(s, fv.x[k], &series);
  const json all = metrics_json(e.metrics, std::nullopt);
  // The scalar metrics by the fixed list of names (null where one is undefined).
  json mv = json::array();
  for (const auto& nme : metric_names)
    mv.push_back(all.contains(nme) && all[nme].is_number() ? num(all[nme].get<double>())
                                                           : json(nullptr));
  p["m"] = mv;
  p["feasible"] = e.design_feasible;
  const std::size_t n = series.t.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + kExploreSamples - 1) / kExploreSamples);
  json cond = json::array(), tau = json::array({json::array(), json::array(), json::array()});
  // The kept samples' times: t0 + i dt (a uniform grid of the trajectory's, every stride-th).
  p["t0"] = n ? series.t[0] : 0.0;
  p["dt"] = n > stride ? series.t[stride] - series.t[0] : 0.0;
  bool uniform = true;
  for (std::size_t i = 0, q = 0; i < n; i += stride, ++q)
    uniform = uniform && std::abs(series.t[i] -
                                  (series.t[0] + static_cast<double>(q) * p["dt"].get<double>())) <=
                             1e-9 * std::max(1.0, std::abs(series.t[i]));
  if (!uniform) {  // a CSV trajectory's own times
    json t = json::array();
    for (std::size_t i = 0; i < n; i += stride) t.push_back(sig(series.t[i], 8));
    p["t"] = t;
  }
  for (std::size_t i = 0; i < n; i += stride) {
    // Four digits: a curve's pixels need no more (the numbers are in the CSV outputs).
    cond.push_back(num(series.cond[i], 4));
    for (int j = 0; j < 3; ++j)
      tau[static_cast<std::size_t>(j)].push_back(num(series.tau[i][j], 4));
  }
  p["tau"] = tau;
  p["cond"] = cond;
  DesignParams d = spec.base;
  for (std::size_t j = 0; j < spec.variables.size(); ++j)
    optim::set_design_key(d, spec.variables[j].key, fv.x[k][j]);
  try {
    p["arcs"] = mechanism_arcs(Model(d));
  } catch (const std::exception&) {
    p["arcs"] = json::array();
  }
  (void)pc;
  return p;
}

const char* const kExploreJs = R"JS(
(function () {
  const D = JSON.parse(document.getElementById('spm-front-data').textContent);
  const P = D.points;
  let A = null, B = null;
  const fmt = (v) => {
    if (v === null || v === undefined) return '-';
    let s = Number(v).toPrecision(6);
    if (s.indexOf('e') < 0 && s.indexOf('.') >= 0) s = s.replace(/0+$/, '').replace(/\.$/, '');
    return s;
  };
  const name = (i) => 'front design #' + P[i].k;
  const tip = (p) => {
    const l = ['#' + p.k + ' (' + p.method + (p.knee ? ', knee' : '') + ')'];
    D.objectives.forEach((o, i) => l.push(o + ': ' + fmt(p.f[i])));
    D.variables.forEach((v, j) => l.push(v + ': ' + fmt(p.x[j])));
    l.push('link_clearance_deg: ' + fmt(p.clearance));
    return l;
  };
  const colour = (i) => i === A ? '#d62728' : i === B ? '#ff7f0e' : 'rgba(31,119,180,0.55)';
  const radius = (i) => (i === A || i === B) ? 7 : 3;
  const charts = [];
  const linked = (canvas, xOf, yOf, xTitle, yTitle) => {
    const c = new Chart(canvas, {
      type: 'scatter',
      data: {datasets: [{data: P.map((p) => ({x: xOf(p), y: yOf(p)}))}]},
      options: {
        animation: false, responsive: false,
        onClick: (e, els) => { if (els.length) pick(els[0].index, e.native.shiftKey); },
        plugins: {legend: {display: false},
                  tooltip: {callbacks: {label: (ctx) => tip(P[ctx.dataIndex])}}},
        scales: {x: {title: {display: true, text: xTitle}}, y: {title: {display: true, text: yTitle}}}
      }
    });
    charts.push(c);
    return c;
  };
  const front = linked(document.getElementById('spm-front-chart'), (p) => p.f[0], (p) => p.f[1],
                       D.objectives[0], D.objectives[1]);
  D.variables.forEach((v, j) => {
    const cv = document.createElement('canvas');
    cv.width = 300; cv.height = 220; cv.className = 'spm-var';
    document.getElementById('spm-vars').appendChild(cv);
    linked(cv, (p) => p.f[0], (p) => p.x[j], D.objectives[0], v);
  });
  const line = (id, yTitle) => new Chart(document.getElementById(id), {
    type: 'line', data: {datasets: []},
    options: {animation: false, responsive: false, parsing: false, normalized: true,
              elements: {point: {radius: 0}},
              scales: {x: {type: 'linear', title: {display: true, text: 't_s'}},
                       y: {title: {display: true, text: yTitle}}}}
  });
  const torque = line('spm-torque', 'torque (N m)');
  const cond = line('spm-cond', 'cond_J');
  const mech = new Chart(document.getElementById('spm-mech'), {
    type: 'scatter', data: {datasets: []},
    options: {animation: false, responsive: false, showLine: true, aspectRatio: 1,
              elements: {point: {radius: 0}}, plugins: {legend: {display: false}},
              scales: {x: {display: false}, y: {display: false}}}
  });
  const xy = (p, v) => v.map((y, i) => ({x: p.t ? p.t[i] : p.t0 + i * p.dt, y: y}));
  const legColours = ['#1f77b4', '#d62728', '#2ca02c'];
  function pick(i, shift) {
    if (shift && A !== null && i !== A) B = i; else { A = i; B = null; }
    render();
  }
  function render() {
    charts.forEach((c) => {
      const ds = c.data.datasets[0];
      ds.pointBackgroundColor = P.map((_, i) => colour(i));
      ds.pointRadius = P.map((_, i) => radius(i));
      c.update();
    });
    const sel = [A, B].filter((i) => i !== null);
    const head = sel.map((i) => '<th>' + name(i) + '</th>').join('');
    let rows = '';
    D.objectives.forEach((o, j) => { rows += '<tr><td class="l">' + o + '</td>' + sel.map((i) => '<td>' + fmt(P[i].f[j]) + '</td>').join('') + '</tr>'; });
    D.variables.forEach((v, j) => { rows += '<tr><td class="l">' + v + '</td>' + sel.map((i) => '<td>' + fmt(P[i].x[j]) + '</td>').join('') + '</tr>'; });
    rows += '<tr><td class="l">method</td>' + sel.map((i) => '<td>' + P[i].method + '</td>').join('') + '</tr>';
    D.metric_names.forEach((mname, q) => {
      if (D.objectives.indexOf(mname) >= 0) return;
      rows += '<tr><td class="l">' + mname + '</td>' + sel.map((i) => '<td>' + fmt(P[i].m[q]) + '</td>').join('') + '</tr>';
    });
    document.getElementById('spm-detail').innerHTML =
      '<h3>' + sel.map(name).join(' against ') + '</h3><table id="spm-detail-table"><tr><th class="l"></th>' + head + '</tr>' + rows + '</table>';
    torque.data.datasets = [];
    cond.data.datasets = [];
    mech.data.datasets = [];
    sel.forEach((i, s) => {
      const p = P[i], dash = s ? [6, 4] : [];
      for (let j = 0; j < 3; ++j)
        torque.data.datasets.push({label: '#' + p.k + ' tau' + (j + 1) + '_Nm', data: xy(p, p.tau[j]),
                                   borderColor: legColours[j], borderDash: dash, borderWidth: 1.5});
      cond.data.datasets.push({label: '#' + p.k + ' cond_J', data: xy(p, p.cond),
                               borderColor: s ? '#ff7f0e' : '#d62728', borderDash: dash, borderWidth: 1.5});
      p.arcs.forEach((arc, k) => mech.data.datasets.push({
        data: arc.map((q) => ({x: q[0], y: q[1]})),
        borderColor: k < 3 ? '#1f77b4' : k < 6 ? '#d62728' : '#888888',
        borderWidth: k < 6 ? 4 : 1.5, borderDash: dash}));
    });
    // The drawing to scale: the same range on both axes, about the sphere's centre.
    let r = 0;
    mech.data.datasets.forEach((ds) => ds.data.forEach((q) => { r = Math.max(r, Math.abs(q.x), Math.abs(q.y)); }));
    r = 1.05 * (r || 1);
    mech.options.scales.x.min = mech.options.scales.y.min = -r;
    mech.options.scales.x.max = mech.options.scales.y.max = r;
    torque.update(); cond.update(); mech.update();
  }
  window.spmExplore = {front: front, charts: charts, pick: pick, points: P,
                       state: () => ({A: A, B: B})};
})();
)JS";

}  // namespace

std::string pareto_explore_section(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                                   const ParetoFrontView& fv, int threads) {
  const ParetoConfig& pc = *cfg.pareto;
  std::string h = "<h2>Explore the front</h2>\n";
  if (fv.points.empty()) return "";
  if (chartjs_source().empty())
    return h +
           "<p class=\"note\">Not shown: Chart.js is not installed (Debian libjs-chart.js; "
           "or SPM_CHARTJS names its chart.min.js).</p>\n";
  std::vector<json> pts(fv.points.size());
  // The scalar metrics' names (numbers or null in metrics_json: the same keys for every design).
  std::vector<std::string> metric_names;
  {
    const json all = metrics_json(Metrics{}, std::nullopt);
    for (auto it = all.begin(); it != all.end(); ++it)
      if (it->is_number() || it->is_null()) metric_names.push_back(it.key());
  }
  par::in_arena(threads, [&] {
    par::for_each(pts.size(),
                  [&](std::size_t k) { pts[k] = front_point(cfg, spec, fv, k, metric_names); });
  });
  json d;
  json objectives = json::array();
  for (const auto& o : pc.objectives) objectives.push_back(o.metric);
  json variables = json::array();
  for (const auto& v : spec.variables) variables.push_back(v.key);
  d["objectives"] = objectives;
  d["variables"] = variables;
  d["points"] = pts;
  d["metric_names"] = metric_names;
  h += "<p>Hover a point for its design; click it for its actuator torques, condition number "
       "and mechanism (at the home pose); shift-click a second point to compare the two side "
       "by side. The small charts show each design variable along the front (against " +
       pc.objectives.front().metric + "), linked to it: a click there picks the same design." +
       (pc.objectives.size() > 2 ? " The front is shown in its first two objectives." : "") +
       " Curves are downsampled to about " + std::to_string(kExploreSamples) +
       " samples.</p>\n"
       "<div class=\"spm-explore\"><canvas id=\"spm-front-chart\" width=\"640\" "
       "height=\"420\"></canvas><div id=\"spm-detail\"><p>Click a front point.</p></div></div>\n"
       "<div class=\"spm-explore\"><canvas id=\"spm-torque\" width=\"520\" height=\"300\"></canvas>"
       "<canvas id=\"spm-cond\" width=\"420\" height=\"300\"></canvas>"
       "<canvas id=\"spm-mech\" width=\"300\" height=\"300\"></canvas></div>\n"
       "<div id=\"spm-vars\" class=\"spm-explore\"></div>\n"
       "<style>.spm-explore{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}"
       "#spm-detail{max-width:520px}#spm-detail table{font-size:90%}</style>\n"
       "<script>" +
       chartjs_source() + "</script>\n<script type=\"application/json\" id=\"spm-front-data\">" +
       script_json(d) + "</script>\n<script>" + kExploreJs + "</script>\n";
  return h;
}

namespace {
const char* const kHeatmapJs = R"JS(
function spmHeatmap(id) {
  const D = JSON.parse(document.getElementById(id + '-data').textContent);
  const nx = D.x.length, ny = D.y.length;
  const finite = D.v.filter((v) => v !== null && (!D.log || v > 0));
  const f = (v) => D.log ? Math.log(v) : v;
  const lo = Math.min(...finite.map(f)), hi = Math.max(...finite.map(f));
  // gnuplot's palette rgb 33,13,10, as the static map draws it.
  const colour = (v) => {
    if (v === null || (D.log && v <= 0)) return '#dddddd';
    const s = hi > lo ? (f(v) - lo) / (hi - lo) : 0.5;
    const c = (u) => Math.round(255 * Math.min(1, Math.max(0, u)));
    return 'rgb(' + c(Math.abs(2 * s - 0.5)) + ',' + c(Math.sin(Math.PI * s)) + ',' +
           c(Math.cos(Math.PI / 2 * s)) + ')';
  };
  const fmt = (v) => {
    let s = Number(v).toPrecision(6);
    if (s.indexOf('e') < 0 && s.indexOf('.') >= 0) s = s.replace(/0+$/, '').replace(/\.$/, '');
    return s;
  };
  const pts = [];
  for (let i = 0; i < nx; ++i) for (let j = 0; j < ny; ++j) pts.push({x: D.x[i], y: D.y[j]});
  const dx = nx > 1 ? (D.x[nx - 1] - D.x[0]) / (nx - 1) : 1, dy = ny > 1 ? (D.y[ny - 1] - D.y[0]) / (ny - 1) : 1;
  new Chart(document.getElementById(id), {
    type: 'scatter',
    data: {datasets: [{data: pts, pointStyle: 'rect', backgroundColor: D.v.map(colour),
                       borderWidth: 0, hoverBorderWidth: 2, hoverBorderColor: '#000',
                       pointRadius: (ctx) => {
                         const a = ctx.chart.scales.x, b = ctx.chart.scales.y;
                         if (!a || !b) return 3;
                         // Chart.js draws a 'rect' point of half-side radius / sqrt(2): a
                         // cell's square, as wide as the narrower of its two sides.
                         return Math.max(1, 0.49 * Math.SQRT2 * Math.min(Math.abs(a.getPixelForValue(dx) - a.getPixelForValue(0)),
                                                                         Math.abs(b.getPixelForValue(dy) - b.getPixelForValue(0))));
                       }}]},
    options: {animation: false, responsive: false,
              plugins: {legend: {display: false}, title: {display: true, text: D.title},
                        tooltip: {callbacks: {label: (ctx) => {
                          const v = D.v[ctx.dataIndex];
                          return [D.x_key + ': ' + fmt(ctx.raw.x), D.y_key + ': ' + fmt(ctx.raw.y),
                                  v === null ? D.metric + ': - (' + D.reason[ctx.dataIndex] + ')'
                                             : D.metric + ': ' + fmt(v) + (D.note ? ' ' + D.note : '')];
                        }}}},
              scales: {x: {type: 'linear', min: D.x[0] - dx / 2, max: D.x[nx - 1] + dx / 2,
                           title: {display: true, text: D.x_key}},
                       y: {type: 'linear', min: D.y[0] - dy / 2, max: D.y[ny - 1] + dy / 2,
                           title: {display: true, text: D.y_key}}}}
  });
}
)JS";
}  // namespace

std::string heatmap_script() {
  if (chartjs_source().empty()) return "";
  return "<script>" + chartjs_source() + "</script>\n<script>" + kHeatmapJs + "</script>\n";
}

std::string heatmap_explorer(const std::string& id, const std::string& title,
                             const std::string& x_key, const std::vector<double>& xs,
                             const std::string& y_key, const std::vector<double>& ys,
                             const std::string& metric, const std::vector<double>& values,
                             const std::vector<std::string>& reasons, bool log,
                             const std::string& note) {
  if (chartjs_source().empty()) return "";
  json d;
  d["x_key"] = x_key;
  d["y_key"] = y_key;
  d["metric"] = metric;
  d["title"] = title;
  d["log"] = log;
  d["note"] = note;
  json jx = json::array(), jy = json::array(), jv = json::array(), jr = json::array();
  for (double v : xs) jx.push_back(std::isfinite(v) ? json(v) : json(nullptr));  // exact
  for (double v : ys) jy.push_back(std::isfinite(v) ? json(v) : json(nullptr));
  for (double v : values) jv.push_back(num(v, 8));
  for (const auto& r : reasons) jr.push_back(r);
  d["x"] = jx;
  d["y"] = jy;
  d["v"] = jv;
  d["reason"] = jr;
  return "<canvas id=\"" + id +
         "\" width=\"640\" height=\"480\" class=\"spm-heat\"></canvas>\n"
         "<script type=\"application/json\" id=\"" +
         id + "-data\">" + script_json(d) + "</script>\n<script>spmHeatmap('" + id +
         "');</script>\n";
}

}  // namespace spm::studies
