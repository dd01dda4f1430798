#include "spm/studies/report.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>

#include "spm/kinematics.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"

namespace spm::studies {

using json = nlohmann::json;

const char* const kTimeseriesHeader =
    "t_s,psi_rad,phi_rad,delta_rad,theta1_rad,theta2_rad,theta3_rad,thetadot1_rad_per_s,"
    "thetadot2_rad_per_s,thetadot3_rad_per_s,tau1_Nm,tau2_Nm,tau3_Nm,tau_acc1_Nm,tau_acc2_Nm,"
    "tau_acc3_Nm,tau_vel1_Nm,tau_vel2_Nm,tau_vel3_Nm,tau_grav1_Nm,tau_grav2_Nm,tau_grav3_Nm,cond_J";

namespace {

constexpr double kRad2Deg = 180.0 / std::numbers::pi;

void put3(std::string& row, const Eigen::Vector3d& v, bool defined = true) {
  for (int i = 0; i < 3; ++i) {
    row += ',';
    if (defined) row += fmt17(v[i]);
  }
}

/// Space-separated gnuplot data: NaN where undefined.
std::string gp_num(double v) { return std::isfinite(v) ? fmt17(v) : std::string("NaN"); }

std::string series_data(const TimeSeries& s) {
  std::string d = "# t thetadot1..3 tau1..3 acc1..3 vel1..3 grav1..3 cond\n";
  for (std::size_t k = 0; k < s.t.size(); ++k) {
    d += gp_num(s.t[k]);
    for (const auto* v : {&s.thetadot[k], &s.tau[k], &s.tau_acc[k], &s.tau_vel[k], &s.tau_grav[k]})
      for (int i = 0; i < 3; ++i) d += ' ' + gp_num((*v)[i]);
    d += ' ' + gp_num(s.cond[k]) + '\n';
  }
  return d;
}

const char* kColors[3] = {"#1f77b4", "#d62728", "#2ca02c"};

std::string line_plot(Gnuplot& gp, const std::string& file, const std::string& title,
                      const std::string& ylabel, int first_col, const std::string& name,
                      int dashed_first_col = 0, const std::string& dashed_name = "") {
  std::string s = "set title " + gp_quote(title) + "\nset xlabel 'time t (s)'\nset ylabel " +
                  gp_quote(ylabel) + "\nset grid\nset key outside right top\nplot ";
  for (int i = 0; i < 3; ++i) {
    s += (i ? ", " : "") + gp_quote(file) + " using 1:" + std::to_string(first_col + i) +
         " with lines lw 2 lc rgb '" + kColors[i] + "' title " +
         gp_quote(name + std::to_string(i + 1));
  }
  if (dashed_first_col)
    for (int i = 0; i < 3; ++i)
      s += ", " + gp_quote(file) + " using 1:" + std::to_string(dashed_first_col + i) +
           " with lines lw 2 dt 2 lc rgb '" + kColors[i] + "' title " +
           gp_quote(dashed_name + std::to_string(i + 1));
  return gp.svg(s);
}

Eigen::Vector3d slerp(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double s) {
  const double om = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
  if (om < 1e-9) return a;
  return (std::sin((1 - s) * om) * a + std::sin(s * om) * b) / std::sin(om);
}

std::string pt(const Eigen::Vector3d& p) {
  return fmt17(p[0]) + ' ' + fmt17(p[1]) + ' ' + fmt17(p[2]) + '\n';
}

std::string mechanism_plot(Gnuplot& gp, const Model& model, const PoseSample& s0) {
  Data d(model);
  if (inverse_kinematics(model, d, s0.Rp) != KinStatus::Ok) return "";
  const double R = model.params().radius;
  std::string axes_u, axes_w, axes_v, prox, dist, plat, base, labels;
  for (int i = 0; i < 3; ++i) {
    axes_u += pt(Eigen::Vector3d::Zero()) + pt(1.3 * R * model.u[i]) + "\n\n";
    axes_w += pt(Eigen::Vector3d::Zero()) + pt(1.15 * R * d.w[i]) + "\n\n";
    axes_v += pt(Eigen::Vector3d::Zero()) + pt(1.3 * R * d.v[i]) + "\n\n";
    for (int k = 0; k <= 40; ++k) prox += pt(R * slerp(model.u[i], d.w[i], k / 40.0));
    prox += "\n\n";
    for (int k = 0; k <= 40; ++k) dist += pt(R * slerp(d.w[i], d.v[i], k / 40.0));
    dist += "\n\n";
    plat += pt(Eigen::Vector3d::Zero()) + pt(R * d.v[i]) + "\n\n";
    base += pt(Eigen::Vector3d::Zero()) + pt(R * model.u[i]) + "\n\n";
    const std::string n = std::to_string(i + 1);
    labels += "set label 'u_" + n + "' at " + fmt17(1.38 * R * model.u[i][0]) + "," +
              fmt17(1.38 * R * model.u[i][1]) + "," + fmt17(1.38 * R * model.u[i][2]) + " center\n";
    labels += "set label 'w_" + n + "' at " + fmt17(1.22 * R * d.w[i][0]) + "," +
              fmt17(1.22 * R * d.w[i][1]) + "," + fmt17(1.22 * R * d.w[i][2]) + " center\n";
    labels += "set label 'v_" + n + "' at " + fmt17(1.38 * R * d.v[i][0]) + "," +
              fmt17(1.38 * R * d.v[i][1]) + "," + fmt17(1.38 * R * d.v[i][2]) + " center\n";
  }
  for (int i = 0; i <= 3; ++i) {
    plat += pt(R * d.v[i % 3]);
    base += pt(R * model.u[i % 3]);
  }
  const std::string fu = gp.data("mech_u.dat", axes_u), fw = gp.data("mech_w.dat", axes_w),
                    fv = gp.data("mech_v.dat", axes_v), fp = gp.data("mech_prox.dat", prox),
                    fd = gp.data("mech_dist.dat", dist), fpl = gp.data("mech_plat.dat", plat),
                    fb = gp.data("mech_base.dat", base);
  const std::string tic = fmtg(R / 2, 3);
  std::string s =
      "set view 62, 32\nset xtics " + tic + "\nset ytics " + tic + "\nset ztics " + tic +
      "\n"
      "set format x '%g'\nset format y '%g'\nset format z '%g'\nunset title\n"
      "set view 62, 32\nset view equal xyz\nset xyplane 0\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n"
      "set zlabel 'z (m)'\nset key outside right top\nset ticslevel 0\n" +
      labels + "splot " + gp_quote(fu) +
      " with lines dt 2 lw 1.5 lc rgb '#555555' title 'base axes u_i', " + gp_quote(fw) +
      " with lines dt 3 lw 1.5 lc rgb '#9467bd' title 'intermediate axes w_i', " + gp_quote(fv) +
      " with lines dt 2 lw 1.5 lc rgb '#2ca02c' title 'platform axes v_i', " + gp_quote(fp) +
      " with lines lw 4 lc rgb '#1f77b4' title 'proximal links (alpha_1)', " + gp_quote(fd) +
      " with lines lw 4 lc rgb '#d62728' title 'distal links (alpha_2)', " + gp_quote(fpl) +
      " with lines lw 2 lc rgb '#2ca02c' title 'platform pyramid', " + gp_quote(fb) +
      " with lines lw 1 lc rgb '#888888' title 'base pyramid'";
  return gp.svg(s, 760, 560, true);
}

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

std::string head(const std::string& title) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" +
         html_escape(title) + "</title>" + css() + "</head><body>\n";
}

std::string figure(const std::string& svg, const std::string& caption) {
  if (svg.empty()) return "";
  return "<figure>" + svg + "<figcaption>" + caption + "</figcaption></figure>\n";
}

std::string tr(const std::string& a, const std::string& b, const std::string& c = "") {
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
  h += tr("mass of one proximal link", fmtg(model.proximal.mass, 8), "kg");
  h += tr("mass of one distal link", fmtg(model.distal.mass, 8), "kg");
  h += tr("platform mass", fmtg(model.platform_mass, 8), "kg");
  h += tr("moving mass (3 legs + platform)", fmtg(model.moving_mass, 8), "kg");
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
         std::string(d.unit) + "</td><td class=\"l\">" + html_escape(std::string(d.what)) +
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
      w += "<li><code>" + html_escape(i.path) + "</code>: " + html_escape(i.message) + "</li>";
    w += "</ul>\n";
  }
  return w + "<h2>Configuration (resolved)</h2>\n<p>Tool: spmopt " SPM_VERSION ". Config file: " +
         html_escape(cfg.config_path) +
         ". Seed: none (the study has no random element; workspace samples are a "
         "Halton sequence).</p>\n<pre>" +
         html_escape(cfg.resolved.dump(2)) + "</pre>\n</body></html>\n";
}

}  // namespace

std::string timeseries_csv(const TimeSeries& s) {
  std::string out = std::string(kTimeseriesHeader) + "\n";
  out.reserve(s.t.size() * 420);
  for (std::size_t k = 0; k < s.t.size(); ++k) {
    std::string row = fmt17(s.t[k]);
    put3(row, s.x[k]);
    put3(row, s.theta[k]);
    put3(row, s.thetadot[k]);
    put3(row, s.tau[k]);
    const bool def = s.split_defined[k] != 0;
    put3(row, s.tau_acc[k], def);
    put3(row, s.tau_vel[k], def);
    put3(row, s.tau_grav[k], def);
    row += ',' + fmt17(s.cond[k]) + '\n';
    out += row;
  }
  return out;
}

PaperFindings paper_findings(const EvaluateResult& r) {
  PaperFindings f;
  const Metrics& m = r.ev.metrics;
  f.smooth_and_regular = r.ev.feasible && m.serial_margin >= 0.1 && m.parallel_margin >= 0.1;
  for (std::size_t k = 0; k < r.series.t.size(); ++k) {
    f.peak_rate = std::max(f.peak_rate, r.series.thetadot[k].cwiseAbs().maxCoeff());
    f.peak_accel = std::max(f.peak_accel, r.series.thetaddot[k].cwiseAbs().maxCoeff());
    if (k > 0)
      f.max_rate_step = std::max(
          f.max_rate_step, (r.series.thetadot[k] - r.series.thetadot[k - 1]).cwiseAbs().maxCoeff());
  }
  if (m.split_samples > 0) {
    f.grav_over_acc = m.rms_tau_acc_Nm > 0 ? m.rms_tau_grav_Nm / m.rms_tau_acc_Nm : 0;
    f.grav_over_vel = m.rms_tau_vel_Nm > 0 ? m.rms_tau_grav_Nm / m.rms_tau_vel_Nm : 0;
    f.gravity_small = m.rms_tau_grav_Nm < m.rms_tau_acc_Nm && m.rms_tau_grav_Nm < m.rms_tau_vel_Nm;
    f.speedup_acc = std::sqrt(f.grav_over_acc);
    f.speedup_vel = std::sqrt(f.grav_over_vel);
  }
  return f;
}

std::string evaluate_report(const StudyConfig& cfg, const Model& model,
                            const std::vector<PoseSample>& samples, const EvaluateResult& r) {
  const Metrics& m = r.ev.metrics;
  std::string h = head("spmopt report: " + cfg.name);
  h += "<h1>" + html_escape(cfg.name) + ": evaluation of one design</h1>\n";
  h += "<p>Inverse dynamics of the spherical 3-RRR over the prescribed orientation trajectory (" +
       std::to_string(samples.size()) + " samples, t = " + fmtg(cfg.trajectory.grid.t_start) +
       " .. " + fmtg(cfg.trajectory.grid.time(samples.size() - 1)) +
       " s, dt = " + fmtg(cfg.trajectory.grid.dt) + " s). " +
       "Conventions: SPEC.md; choices: docs/MODEL.md.</p>\n";
  if (r.ev.feasible)
    h += "<p class=\"ok\">Feasible: the design follows the whole trajectory.</p>\n";
  else
    h += "<p class=\"bad\">Infeasible: " + html_escape(r.ev.infeasibility.message()) +
         ". The plots and metrics below cover the " + std::to_string(m.samples) +
         " samples before it.</p>\n";
  h += "<h2>Design</h2>\n" + design_table(model);
  if (cfg.paper_findings)
    h +=
        "<p class=\"note\">The seed paper gives no link or platform densities. The densities above "
        "are this "
        "config's assumptions; every torque scales linearly with them (all three together), and "
        "the "
        "split between "
        "gravity and inertial terms depends on their ratios and on the radius.</p>\n";
  std::string plots;
  if (!Gnuplot::available()) {
    h += "<p class=\"bad\">gnuplot was not found on this machine: the plots are omitted (install "
         "gnuplot-nox).</p>\n";
  } else if (!r.series.t.empty()) {
    Gnuplot gp;
    const std::string file = gp.data("series.dat", series_data(r.series));
    h += "<h2>Mechanism</h2>\n" + figure(mechanism_plot(gp, model, samples.front()),
                                         "The mechanism at t = " + fmtg(samples.front().t) +
                                             " s, projected: the nine axes through O, base axes "
                                             "u_i (dashed grey), intermediate axes w_i, "
                                             "platform axes v_i, proximal arcs (blue) from u_i to "
                                             "w_i and distal arcs (red) from w_i to v_i.");
    h += "<h2>Rates, torques and conditioning (as the paper's Figs. 4-7)</h2>\n";
    h += figure(line_plot(gp, file, "Actuated joint rates (paper Fig. 4)", "thetadot (rad/s)", 2,
                          "thetadot"),
                "Actuated joint rates thetadot_i = (J omega)_i.");
    h += figure(
        line_plot(gp, file, "Acceleration term (paper Fig. 5)", "tau_acc (N m)", 8, "tau_acc"),
        "Acceleration term (J_x^T)^-1 M(x) xddot of eq. (15).");
    h += figure(line_plot(gp, file, "Velocity term (paper Fig. 6)", "tau_vel (N m)", 11, "tau_vel"),
                "Velocity (Coriolis and centrifugal) term (J_x^T)^-1 c(x, xdot).");
    h += figure(
        line_plot(gp, file, "Actuator torques with the gravity term (paper Fig. 7)", "torque (N m)",
                  5, "tau", 14, "tau_grav"),
        "Total actuator torques tau_i (solid) and their gravity terms (J_x^T)^-1 F(x) (dashed).");
    h += figure(gp.svg("set title 'Condition number of J = B^-1 A'\nset xlabel 'time t (s)'\nset "
                       "ylabel 'kappa(J) (2-norm)'\n"
                       "set grid\nunset key\nplot " +
                       gp_quote(file) + " using 1:17 with lines lw 2 lc rgb '#444444'"),
                "2-norm condition number of the Jacobian over time (1 is isotropic).");
  }
  // Paper findings: for the paper's case, or when the config asks (report.paper_findings).
  if (cfg.paper_findings) {
    const PaperFindings f = paper_findings(r);
    h += "<h2>Paper findings, checked for this design</h2>\n";
    h += "<h3>1. Are the actuated joint rates smooth and singularity-free? (Fig. 4)</h3>\n<p>";
    if (f.smooth_and_regular)
      h += "<span class=\"ok\">Yes.</span> ";
    else
      h += "<span class=\"bad\">No.</span> ";
    h += "Peak |thetadot| = " + fmtg(f.peak_rate, 5) +
         " rad/s, peak |thetaddot| = " + fmtg(f.peak_accel, 5) +
         " rad/s^2; the largest change of a rate between consecutive samples is " +
         fmtg(f.max_rate_step, 4) +
         " rad/s. The smallest serial margin |B_ii|/(sin a1 sin a2) is " +
         fmtg(m.serial_margin, 4) + " and the smallest parallel margin |det A|/sin^3 a2 is " +
         fmtg(m.parallel_margin, 4) +
         " (both 1 for orthogonal axes, 0 at a singularity; the verdict asks at least 0.1 and "
         "feasibility); the "
         "condition number stays within [" +
         fmtg(m.min_cond, 5) + ", " + fmtg(m.max_cond, 5) + "].</p>\n";
    h += "<h3>2. Is the gravity term small against the acceleration and velocity terms? (Figs. "
         "5-7)</h3>\n<p>";
    if (m.split_samples == 0) {
      h += "The split is undefined on every sample (sin(phi) = 0).</p>\n";
    } else {
      h += std::string(f.gravity_small ? "<span class=\"ok\">Yes</span>"
                                       : "<span class=\"bad\">No</span>") +
           ", for the densities given: RMS over joints and samples of the acceleration term " +
           fmtg(m.rms_tau_acc_Nm, 5) + " N m, of the velocity term " + fmtg(m.rms_tau_vel_Nm, 5) +
           " N m, of the gravity term " + fmtg(m.rms_tau_grav_Nm, 5) +
           " N m (gravity / acceleration = " + fmtg(f.grav_over_acc, 4) +
           ", gravity / velocity = " + fmtg(f.grav_over_vel, 4) + "; gravity carries " +
           fmtg(100 * m.gravity_rms_share, 4) +
           "% of the RMS torque). The verdict asks the gravity RMS to be below both.</p>\n";
      h +=
          "<p>Where the paper's claim holds: running the same path k times faster multiplies the "
          "acceleration and "
          "velocity terms by k^2 and leaves gravity unchanged, so the gravity RMS falls below the "
          "acceleration RMS "
          "for k &gt; " +
          fmtg(f.speedup_acc, 4) + " and below the velocity RMS for k &gt; " +
          fmtg(f.speedup_vel, 4) +
          ". Scaling all densities together changes nothing in these ratios. The size matters: the "
          "same "
          "densities at other radii give</p>\n";
      h += "<table><tr><th>R (m)</th><th>RMS tau_acc (N m)</th><th>RMS tau_vel (N m)</th><th>RMS "
           "tau_grav (N m)</th>"
           "<th>gravity below both?</th></tr>\n";
      for (const auto& row : r.radius_scan) {
        if (!row.feasible) {
          h += "<tr><td>" + fmtg(row.radius_m, 4) + "</td><td colspan=\"4\">infeasible</td></tr>\n";
          continue;
        }
        const bool small = row.rms_grav < row.rms_acc && row.rms_grav < row.rms_vel;
        h += "<tr><td>" + fmtg(row.radius_m, 4) + "</td><td>" + fmtg(row.rms_acc, 5) + "</td><td>" +
             fmtg(row.rms_vel, 5) + "</td><td>" + fmtg(row.rms_grav, 5) + "</td><td>" +
             (small ? "yes" : "no") + "</td></tr>\n";
      }
      h += "</table>\n";
    }
  }
  h += "<h2>Metrics</h2>\n" + metrics_table(m, r.workspace);
  if (r.workspace)
    h += "<p>Workspace: " + std::to_string(r.workspace->samples) +
         " orientations (Halton, uniform in the Haar measure) within the tilt-and-torsion region "
         "of the config; "
         "unreachable or singular orientations count 1/kappa = 0.</p>\n";
  return h + footer(cfg);
}

std::string sweep_csv(const StudyConfig& cfg, const SweepResult& r) {
  std::string out;
  for (const auto& ax : cfg.sweep) out += ax.key + ",";
  out += "feasible";
  std::vector<const MetricDef*> cols;
  for (const MetricDef& d : metric_table()) {
    if (d.needs_workspace && !cfg.workspace) continue;
    cols.push_back(&d);
    for (int i = 0; i < components(d); ++i) out += "," + component_name(d, i);
  }
  out += ",infeasible_reason,infeasible_t_s,infeasible_leg\n";
  for (const auto& p : r.points) {
    std::string row;
    for (double v : p.values) row += fmt17(v) + ",";
    const bool f = p.ev.feasible;
    row += f ? "true" : "false";
    const WorkspaceResult* w = p.workspace ? &*p.workspace : nullptr;
    // Empty where undefined: a trajectory metric of an infeasible design, a split without samples.
    for (const MetricDef* d : cols) {
      const bool defined = (f || d->design_only) && metric_defined(*d, p.ev.metrics, w);
      for (int i = 0; i < components(*d); ++i)
        row += "," + (defined ? fmt17(metric_component(*d, p.ev.metrics, w, i)) : std::string());
    }
    if (f) {
      row += ",,,";
    } else {
      row += std::string(",") + to_string(p.ev.infeasibility.reason) + "," +
             fmt17(p.ev.infeasibility.t) + "," +
             (p.ev.infeasibility.leg >= 0 ? std::to_string(p.ev.infeasibility.leg + 1)
                                          : std::string());
    }
    out += row + "\n";
  }
  return out;
}

std::string sweep_report(const StudyConfig& cfg, const SweepResult& r) {
  std::string h = head("spmopt report: " + cfg.name);
  std::size_t feasible = 0;
  for (const auto& p : r.points) feasible += p.ev.feasible ? 1 : 0;
  h += "<h1>" + html_escape(cfg.name) + ": design-space sweep</h1>\n";
  h += "<p>" + std::to_string(r.points.size()) + " designs over ";
  for (std::size_t a = 0; a < cfg.sweep.size(); ++a)
    h += (a ? " and " : "") + cfg.sweep[a].key + " from " + fmtg(cfg.sweep[a].from) + " to " +
         fmtg(cfg.sweep[a].to) + " (" + std::to_string(cfg.sweep[a].steps) + " steps)";
  h += "; " + std::to_string(feasible) + " feasible over the whole trajectory. Evaluated on " +
       plural(static_cast<std::size_t>(r.threads), "thread") + " in " + fmtg(r.wall_s, 4) +
       " s. Each design: the config's design with the swept keys replaced.</p>\n";
  Model base(cfg.design);
  h += "<h2>Base design</h2>\n" + design_table(base);
  // The atlas: the metric table's rows marked for it.
  struct M {
    std::string key, label;
    bool log;
    const MetricDef* def;
    double get(const SweepPoint& p) const { return sweep_value(p, *def); }
  };
  std::vector<M> metrics;
  for (const MetricDef& d : metric_table())
    if (d.atlas && (!d.needs_workspace || cfg.workspace))
      metrics.push_back(
          {std::string(d.name),
           std::string(d.label) + (d.unit.empty() ? "" : " (" + std::string(d.unit) + ")"),
           d.log_scale, &d});
  if (!Gnuplot::available()) {
    h += "<p class=\"bad\">gnuplot was not found on this machine: the plots are omitted (install "
         "gnuplot-nox).</p>\n";
  } else {
    Gnuplot gp;
    h += "<h2>Performance atlas</h2>\n";
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (const auto& mt : metrics) {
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
          data += fmt17(p.values[0]) + ' ' + fmt17(p.values[1]) + ' ' +
                  gp_num(ok ? mt.get(p) : nan) + '\n';
          if ((k + 1) % static_cast<std::size_t>(n2) == 0) data += '\n';
          if (!ok) bad += fmt17(p.values[0]) + ' ' + fmt17(p.values[1]) + '\n';
        }
      }
      const std::string fd = gp.data(std::string(mt.key) + ".dat", data);
      const std::string fb =
          gp.data(std::string(mt.key) + "_bad.dat", bad.empty() ? "NaN NaN\n" : bad);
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
        s = "set title " +
            gp_quote(std::string(mt.label) + (always ? "" : " (crosses: infeasible)")) +
            "\nset xlabel " + gp_quote(cfg.sweep[0].key) + "\nset ylabel " +
            gp_quote(cfg.sweep[1].key) + "\nset cblabel " + gp_quote(mt.label) +
            "\nset palette rgb 33,13,10\nset object 1 rectangle from graph 0,0 to graph 1,1 "
            "behind fillcolor rgb '#dddddd' fillstyle solid noborder\nset autoscale fix\n" +
            (mt.log ? "set logscale cb\n" : "") + "set key outside right bottom\nplot " +
            gp_quote(fd) + " using 1:2:3 with image pixels notitle, " + gp_quote(fb) +
            " using 1:2 with points pt 2 ps 0.8 lc rgb '#000000' title 'infeasible'\n";
      }
      const std::string caption =
          always ? std::string(mt.label) +
                       ": a property of the workspace, not of the trajectory, so shown for every "
                       "design."
                 : std::string(mt.label) + (cfg.sweep.size() == 1
                                                ? "; infeasible designs marked on the axis."
                                                : "; grey cells with crosses: infeasible designs.");
      h += figure(gp.svg(s, 760, cfg.sweep.size() == 1 ? 360 : 520), caption);
    }
  }
  // Best designs
  h += "<h2>Best feasible designs</h2>\n<table><tr><th class=\"l\">metric</th><th>best value</th>";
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
  // Infeasibility reasons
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
  return h + footer(cfg);
}

namespace {

std::string pair_plot(Gnuplot& gp, const std::string& fa, const std::string& fb,
                      const std::string& title, const std::string& ylabel, int first_col, int ncols,
                      const std::string& name) {
  std::string s = "set title " + gp_quote(title) + "\nset xlabel 'time t (s)'\nset ylabel " +
                  gp_quote(ylabel) + "\nset grid\nset key outside right top\nplot ";
  for (int i = 0; i < ncols; ++i) {
    const std::string n = ncols > 1 ? std::to_string(i + 1) : "";
    s += (i ? ", " : "") + gp_quote(fb) + " using 1:" + std::to_string(first_col + i) +
         " with lines lw 2 lc rgb '" + kColors[i] + "' title " + gp_quote(name + n + " best");
    s += ", " + gp_quote(fa) + " using 1:" + std::to_string(first_col + i) +
         " with lines lw 1.5 dt 2 lc rgb '" + kColors[i] + "' title " +
         gp_quote(name + n + " design block");
  }
  return gp.svg(s);
}

std::string v(double x) { return std::isfinite(x) ? fmtg(x, 8) : std::string("&ndash;"); }

}  // namespace

std::string optimize_report(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                            const optim::OptimizeResult& r, const EvaluateResult& ref,
                            const EvaluateResult& best, const StoreView& sv) {
  const OptimizeConfig& oc = *cfg.optimize;
  std::string h = head("spmopt report: " + cfg.name + (sv.partial.empty() ? "" : " (partial)"));
  h += "<h1>" + html_escape(cfg.name) + ": design optimization</h1>\n" + partial_banner(sv);
  std::size_t failed = 0;
  for (const auto& s : r.starts) failed += s.failed ? 1 : 0;
  h += "<p>" + std::string(oc.maximize ? "Maximize " : "Minimize ") + "<b>" + oc.objective +
       "</b> over ";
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
  if (!r.found) {
    h += "<p class=\"bad\">No feasible design was found.</p>\n";
  } else {
    std::string imp;
    if (r.reference.feasible && r.reference.objective != 0) {
      const double rel = (oc.maximize ? r.best.objective - r.reference.objective
                                      : r.reference.objective - r.best.objective) /
                         std::abs(r.reference.objective);
      imp = " (" + fmtg(100 * rel, 4) + "% " + (rel >= 0 ? "better" : "worse") +
            " than the design block's " + fmtg(r.reference.objective, 8) + ")";
    } else {
      imp = r.reference.design_feasible
                ? " (the design block's point violates the constraints)"
                : " (the design block's point cannot follow the trajectory)";
    }
    h += "<p class=\"ok\">Best: " + oc.objective + " = " + fmtg(r.best.objective, 10) + imp +
         ", found by start " + std::to_string(r.best_start) + " at its evaluation " +
         std::to_string(r.best_eval) + ".</p>\n";
  }
  // Parameters side by side
  h += "<h2>Best design beside the design block</h2>\n<table><tr><th "
       "class=\"l\">key</th><th>design block</th>"
       "<th>best</th><th>bounds</th></tr>\n";
  const json& block = cfg.resolved["design"];
  const json bestblock = r.found ? design_block(cfg, r.best.x) : block;
  for (auto it = block.begin(); it != block.end(); ++it) {
    std::string bounds = "fixed";
    for (const auto& var : spec.variables)
      if (var.key == it.key()) bounds = "[" + fmtg(var.lo) + ", " + fmtg(var.hi) + "]";
    h += "<tr><td class=\"l\">" + it.key() + "</td><td>" + html_escape(it.value().dump()) +
         "</td><td>" + html_escape(bestblock[it.key()].dump()) + "</td><td>" + bounds +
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
  // Constraints
  if (!spec.constraints.empty()) {
    h += "<h2>Constraints</h2>\n<table><tr><th "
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
  }
  if (Gnuplot::available()) {
    Gnuplot gp;
    // Convergence: best feasible objective so far, per start.
    std::string conv;
    for (const auto& s : r.starts) {
      double bsf = NAN;
      for (std::size_t k = 0; k < s.history.size(); ++k) {
        const auto& p = s.history[k];
        if (p.feasible &&
            (std::isnan(bsf) || (oc.maximize ? p.objective > bsf : p.objective < bsf)))
          bsf = p.objective;
        conv += std::to_string(k + 1) + ' ' + gp_num(bsf) + '\n';
      }
      conv += "\n\n";
    }
    const std::string fc = gp.data("convergence.dat", conv);
    h +=
        "<h2>Convergence</h2>\n" +
        figure(
            gp.svg("set title " + gp_quote("Best feasible " + oc.objective + " so far, per start") +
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
      h += figure(pair_plot(gp, fa, fb, "Actuator torques", "tau (N m)", 5, 3, "tau"),
                  "Total actuator torques.");
      h += figure(pair_plot(gp, fa, fb, "Gravity term", "tau_grav (N m)", 14, 3, "tau_grav"),
                  "Gravity terms.");
      h += figure(pair_plot(gp, fa, fb, "Condition number of J", "kappa(J)", 17, 1, "kappa"),
                  "Condition number.");
    }
  }
  // Starts
  h += "<h2>Starts</h2>\n<table><tr><th>start</th><th>seed</th><th class=\"l\">status "
       "(solver)</th><th>evaluations</th>"
       "<th>gradients</th><th>time (s)</th><th>end objective</th><th>end feasible</th><th "
       "class=\"l\">end point</th></tr>\n";
  for (const auto& s : r.starts) {
    std::string pt;
    for (std::size_t j = 0; j < s.x_end.size(); ++j) pt += (j ? ", " : "") + fmtg(s.x_end[j], 6);
    h += "<tr><td>" + std::to_string(s.index) + "</td><td>" + std::to_string(s.seed) +
         "</td><td class=\"l\">" + html_escape(s.solve.status) +
         (s.failed ? " <span class=\"bad\">failed</span>" : "") + " (" + html_escape(s.solve.used) +
         ")" + (s.error.empty() ? "" : ": " + html_escape(s.error)) + "</td><td>" +
         std::to_string(s.history.size()) + "</td><td>" + std::to_string(s.solve.gradient_evals) +
         "</td><td>" + fmtg(s.solve.seconds, 3) + "</td><td>" +
         (s.end.design_feasible ? fmtg(s.end.objective, 8) : "infeasible") + "</td><td>" +
         (s.end.feasible ? "yes" : "no") + "</td><td class=\"l\">" + pt + "</td></tr>\n";
  }
  h += "</table>\n" + store_section(sv);
  return h + footer(cfg);
}

std::string pareto_report(const StudyConfig& cfg, const optim::ProblemSpec& spec,
                          std::size_t methods,
                          const std::function<ParetoMethodView(std::size_t)>& method,
                          const ParetoFrontView& fv, const StoreView& sv) {
  const ParetoConfig& pc = *cfg.pareto;
  const std::size_t m = pc.objectives.size();
  std::vector<ParetoMethodView> views;
  for (std::size_t k = 0; k < methods; ++k) views.push_back(method(k));
  std::string h = head("spmopt report: " + cfg.name + (sv.partial.empty() ? "" : " (partial)"));
  h += "<h1>" + html_escape(cfg.name) + ": Pareto front</h1>\n" + partial_banner(sv) +
       "<p>Objectives: ";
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
  // Methods table
  h += "<h2>Methods</h2>\n<table><tr><th class=\"l\">method</th><th>evaluations</th>"
       "<th>faults</th><th>failed solver runs</th><th>front points</th>"
       "<th>hypervolume</th><th>of the merged front</th><th>spacing</th><th>time (s)</th></tr>\n";
  std::string warnings;
  for (const auto& v : views) {
    h += "<tr><td class=\"l\">" + v.name +
         (v.error.empty() ? "" : " <span class=\"bad\">" + html_escape(v.error) + "</span>") +
         "</td><td>" + std::to_string(v.evaluations) + "</td><td" +
         (2 * v.faults > v.evaluations ? " class=\"bad\"" : "") + ">" + std::to_string(v.faults) +
         "</td><td>" +
         (v.solver_runs ? std::to_string(v.failed_runs) + " of " + std::to_string(v.solver_runs)
                        : std::string("-")) +
         "</td><td>" + std::to_string(v.front.size()) + "</td><td>" + fmtg(v.hypervolume, 8) +
         "</td><td>" +
         (v.warning.empty() ? fmtg(100 * v.ratio, 5) + "%"
                            : std::string("<span class=\"bad\">not shown</span>")) +
         "</td><td>" + fmtg(v.spacing, 4) + "</td><td>" + fmtg(v.seconds, 4) + "</td></tr>\n";
    if (!v.warning.empty())
      warnings += "<li><b>" + html_escape(v.name) + "</b>: " + html_escape(v.warning) + "</li>";
  }
  h += "</table>\n";
  if (!warnings.empty())
    h += "<p class=\"bad\"><b>Warning:</b> these methods' fronts are not results, and their "
         "share of the merged front's hypervolume is not shown:</p><ul>" +
         warnings + "</ul>\n";
  if (fv.reference.empty()) {
    h += "<p>No hypervolume: no method found a feasible design, so there is no reference point. "
         "nnc:";
  } else {
    h += "<p>Hypervolume against the reference point (";
    for (std::size_t i = 0; i < fv.reference.size(); ++i)
      h += (i ? ", " : "") + fmtg(fv.reference[i], 8);
    h += "), the same for every method; merged front: " + fmtg(fv.hv_merged, 8) + ". nnc:";
  }
  h += " normalized normal constraint (Messac 2003); epsilon_constraint: the first objective "
       "minimized "
       "with the others bounded on an even grid; weighted_sum: cannot reach non-convex parts of a "
       "front; nsga2: "
       "pagmo's NSGA-II, constraints by a death penalty (an infeasible design scores 1e10 in every "
       "objective).</p>\n";
  if (Gnuplot::available() && !fv.points.empty()) {
    Gnuplot gp;
    const char* colors[6] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
    std::vector<std::pair<std::size_t, std::size_t>> pairs = {{0, 1}};
    if (m == 3) pairs = {{0, 1}, {0, 2}, {1, 2}};
    for (const auto& [a, b] : pairs) {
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
        s +=
            ", " + gp_quote(gp.data("dom.dat", dd)) +
            " using 1:2 with points pt 6 ps 1.6 lc rgb '#000000' title 'dominate the design block'";
      if (!dk.empty())
        s += ", " + gp_quote(gp.data("knee.dat", dk)) +
             " using 1:2 with points pt 13 ps 2.2 lc rgb '#ff7f0e' title 'knee'";
      if (!fv.baseline.empty())
        s += ", " +
             gp_quote(
                 gp.data("base.dat", fmt17(fv.baseline[a]) + " " + fmt17(fv.baseline[b]) + "\n")) +
             " using 1:2 with points pt 3 ps 2.5 lc rgb '#000000' title 'design block'";
      h +=
          figure(gp.svg(s, 800, 480),
                 "Each method's non-dominated designs, the merged front, the design block's design "
                 "the front designs that dominate it, and the knee.");
    }
    // Torque plots of the baseline, the knee and each extreme.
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
    h += "<h2>Torques of the design block, the knee and the extremes</h2>\n";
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
      h += figure(
          line_plot(gp, f, "Actuator torques and gravity terms: " + picks[k].first, "torque (N m)",
                    5, "tau", 14, "tau_grav"),
          html_escape(picks[k].first + ": " + params) +
              (r.ev.feasible ? ""
                             : " (infeasible: " + html_escape(r.ev.infeasibility.message()) + ")"));
    }
  }
  // Front table
  h += "<h2>The front</h2>\n<table><tr><th>#</th>";
  for (const auto& o : pc.objectives) h += "<th>" + o.metric + "</th>";
  for (const auto& v : spec.variables) h += "<th>" + v.key + "</th>";
  h += "<th class=\"l\">method</th><th class=\"l\">note</th></tr>\n";
  for (std::size_t k = 0; k < fv.points.size(); ++k) {
    h += "<tr><td>" + std::to_string(k) + "</td>";
    for (double v : fv.points[k]) h += "<td>" + fmtg(v, 8) + "</td>";
    for (double v : fv.x[k]) h += "<td>" + fmtg(v, 6) + "</td>";
    std::string note = static_cast<long>(k) == fv.knee ? "knee" : "";
    if (std::find(fv.dominating.begin(), fv.dominating.end(), k) != fv.dominating.end())
      note += std::string(note.empty() ? "" : ", ") + "dominates the design block";
    h += "<td class=\"l\">" + fv.method[k] + "</td><td class=\"l\">" + note + "</td></tr>\n";
  }
  h += "</table>\n" + store_section(sv);
  return h + footer(cfg);
}

StoreView store_view(StudyStore& store, const std::string& partial) {
  StoreView v;
  v.partial = partial;
  v.faults = store.faults();
  v.path = store.path();
  v.run = store.run_number();
  v.resumed = store.resumed();
  v.reused = store.reused();
  v.replayed = store.replayed();
  v.stored_at_open = store.stored_at_open();
  v.tasks_at_open = store.tasks_at_open();
  return v;
}

std::string partial_banner(const StoreView& sv) {
  if (sv.partial.empty()) return "";
  return "<p class=\"bad\"><b>PARTIAL RESULTS.</b> " + html_escape(sv.partial) +
         " Everything finished so far is in the study store; <code>spmopt run CONFIG "
         "--resume</code> "
         "continues the study without computing it again.</p>\n";
}

std::string store_section(const StoreView& sv) {
  std::string h = "<h2>Faults and infeasible evaluations</h2>\n";
  std::size_t n = 0;
  for (const auto& [reason, count] : sv.faults.by_reason) n += count;
  if (n == 0 && sv.faults.failed_tasks.empty()) {
    h += "<p>None of the " + std::to_string(sv.faults.evaluations) +
         " recorded evaluations failed or was infeasible, and no solver ended with an error.</p>\n";
  } else {
    h += "<p>Of the " + std::to_string(sv.faults.evaluations) + " recorded evaluations, " +
         std::to_string(n) +
         " could not be used, by reason (an exception or a non-finite metric is a fault; the "
         "others are designs that cannot follow the trajectory). Each is in the store with its "
         "reason; the study went on.</p>\n<table><tr><th class=\"l\">reason</th><th>"
         "evaluations</th></tr>\n";
    for (const auto& [reason, count] : sv.faults.by_reason)
      h += "<tr><td class=\"l\">" + html_escape(reason) + "</td><td>" + std::to_string(count) +
           "</td></tr>\n";
    h += "</table>\n";
    if (!sv.faults.failed_tasks.empty()) {
      h += "<p>" + std::to_string(sv.faults.failed_tasks.size()) +
           " solver run(s) ended with an error status; their starts are marked failed and never "
           "give the best design:</p>\n<table><tr><th class=\"l\">task</th><th class=\"l\">"
           "status</th><th class=\"l\">error</th></tr>\n";
      for (const auto& t : sv.faults.failed_tasks)
        h += "<tr><td class=\"l\">" + html_escape(t.task) + "</td><td class=\"l\">" +
             html_escape(t.status) + "</td><td class=\"l\">" + html_escape(t.error) +
             "</td></tr>\n";
      h += "</table>\n";
    }
  }
  h += "<h2>Study store</h2>\n<p>Every evaluation is recorded in <code>" + html_escape(sv.path) +
       "</code> (SQLite; schema in docs/STORE.md). This is run " + std::to_string(sv.run) +
       (sv.resumed
            ? ", a resume: it found " + std::to_string(sv.stored_at_open) + " evaluations and " +
                  std::to_string(sv.tasks_at_open) + " finished tasks there and took " +
                  std::to_string(sv.reused) + " evaluations and " + std::to_string(sv.replayed) +
                  " solver steps from the store instead of computing them."
            : ".") +
       "</p>\n";
  return h;
}

nlohmann::json store_json(const StoreView& sv) {
  nlohmann::json by = nlohmann::json::object();
  for (const auto& [reason, count] : sv.faults.by_reason) by[reason] = count;
  nlohmann::json failed = nlohmann::json::array();
  for (const auto& t : sv.faults.failed_tasks)
    failed.push_back({{"task", t.task}, {"status", t.status}, {"error", t.error}});
  return {{"faults",
           {{"evaluations_recorded", sv.faults.evaluations},
            {"by_reason", by},
            {"failed_tasks", failed}}},
          {"store",
           {{"path", sv.path},
            {"run", sv.run},
            {"resumed", sv.resumed},
            {"evaluations_reused", sv.reused},
            {"solver_steps_replayed", sv.replayed}}}};
}

}  // namespace spm::studies
