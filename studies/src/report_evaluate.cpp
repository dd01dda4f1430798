#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "spm/clearance.hpp"
#include "spm/kinematics.hpp"
#include "spm/studies/html.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/report.hpp"

// report.html of an evaluate study.

namespace spm::studies {

std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> payload_box_edges(
    const DesignParams& p, const Eigen::Matrix3d& Rp) {
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> edges;
  if (!(p.payload_mass > 0) || p.payload_inertia.isZero(0)) return edges;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(p.payload_inertia);
  const Eigen::Vector3d I = es.eigenvalues();
  Eigen::Vector3d half;
  for (int k = 0; k < 3; ++k)
    half[k] = 0.5 * std::sqrt(std::max(0.0, 6 * (I.sum() - 2 * I[k]) / p.payload_mass));
  auto corner = [&](int c) {
    Eigen::Vector3d local = p.payload_com;
    for (int k = 0; k < 3; ++k)
      local += ((c >> k) & 1 ? half[k] : -half[k]) * es.eigenvectors().col(k);
    return Eigen::Vector3d(Rp * local);
  };
  for (int c = 0; c < 8; ++c)
    for (int k = 0; k < 3; ++k)
      if (!((c >> k) & 1)) edges.push_back({corner(c), corner(c | (1 << k))});
  return edges;
}

namespace {

std::string pt(const Eigen::Vector3d& p) {
  return fmt17(p[0]) + ' ' + fmt17(p[1]) + ' ' + fmt17(p[2]) + '\n';
}

/// The mechanism at pose s0; the links `link_a` and `link_b` (spm/clearance.hpp's indices, -1:
/// none) drawn over in black, and the payload as a body: its centre of mass and the box of its
/// mass and inertia (payload_box_edges).
std::string mechanism_plot(Gnuplot& gp, const Model& model, const PoseSample& s0, int link_a = -1,
                           int link_b = -1) {
  Data d(model);
  if (inverse_kinematics(model, d, s0.Rp) != KinStatus::Ok) return "";
  const double R = model.params().radius;
  std::string closest, payload;
  for (int l : {link_a, link_b}) {
    if (l < 0 || l >= kLinks) continue;
    const int i = link_leg(l);
    const Eigen::Vector3d a = is_distal(l) ? d.w[i] : model.u[i];
    const Eigen::Vector3d b = is_distal(l) ? d.v[i] : d.w[i];
    for (int k = 0; k <= 40; ++k) closest += pt(R * slerp(a, b, k / 40.0));
    closest += "\n\n";
  }
  std::string payload_box;
  if (model.params().payload_mass > 0) {
    payload = pt(s0.Rp * model.params().payload_com) + "\n";
    for (const auto& [p, q] : payload_box_edges(model.params(), s0.Rp))
      payload_box += pt(p) + pt(q) + "\n\n";
  }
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
  if (!closest.empty())
    s += ", " + gp_quote(gp.data("mech_closest.dat", closest)) +
         " with lines lw 6 lc rgb '#000000' title 'closest pair of links'";
  if (!payload_box.empty())
    s += ", " + gp_quote(gp.data("mech_payload_box.dat", payload_box)) +
         " with lines lw 2 lc rgb '#ff7f0e' title 'payload (box of its mass and inertia)'";
  if (!payload.empty())
    s += ", " + gp_quote(gp.data("mech_payload.dat", payload)) +
         " with points pt 7 ps 2 lc rgb '#ff7f0e' title 'payload centre of mass'";
  return gp.svg_later(s, 760, 560, true);
}

/// The mechanism and the paper's Figs. 4-7 (or why there are none).
std::string plots_section(const Model& model, const EvaluateResult& r, double cfg_dt, int jobs) {
  std::string h;
  if (!Gnuplot::available()) {
    h += "<p class=\"bad\">gnuplot was not found on this machine: the plots are omitted (install "
         "gnuplot-nox).</p>\n";
  } else if (!r.series.t.empty()) {
    Gnuplot gp;
    const std::string file = gp.data("series.dat", series_data(r.series));
    // Drawn where the links come closest (the first sample otherwise).
    const LinkClearanceAt& at = r.ev.metrics.link_clearance_at;
    const std::string closest =
        at.link_a >= 0
            ? ", the closest pair of links (" + std::string(link_name(at.link_a)) + " and " +
                  link_name(at.link_b) + ", " + fmtg(r.ev.metrics.link_clearance_deg, 6) +
                  " deg apart, " + to_string(model.params().link_layers) + " layers) in black"
            : std::string();
    h += "<h2>Mechanism</h2>\n" +
         html::figure(
             mechanism_plot(gp, model, r.drawn, at.link_a, at.link_b),
             "The mechanism at t = " + fmtg(r.drawn.t) +
                 " s, projected: the nine axes through O, base axes "
                 "u_i (dashed grey), intermediate axes w_i, "
                 "platform axes v_i, proximal arcs (blue) from u_i to "
                 "w_i and distal arcs (red) from w_i to v_i" +
                 closest +
                 (model.params().payload_mass > 0 ? ", the payload's centre of mass (orange)"
                                                  : std::string()) +
                 ".");
    h += "<h2>Rates, torques and conditioning (as the paper's Figs. 4-7)</h2>\n";
    if (r.series_bucket > 1)
      h += "<p class=\"note\">The curves are drawn from a summary of the " +
           std::to_string(r.ev.metrics.samples) + " evaluated samples: in buckets of " +
           std::to_string(r.series_bucket) +
           " consecutive samples, each curve passes through its least and greatest value in "
           "every bucket (peaks exact, their times within " +
           fmtg(static_cast<double>(r.series_bucket) * cfg_dt, 4) +
           " s). timeseries.csv holds every sample.</p>\n";
    h += html::figure(line_plot(gp, file, "Actuated joint rates (paper Fig. 4)", "thetadot (rad/s)",
                                2, "thetadot"),
                      "Actuated joint rates thetadot_i = (J omega)_i.");
    h += html::figure(
        line_plot(gp, file, "Acceleration term (paper Fig. 5)", "tau_acc (N m)", 8, "tau_acc"),
        "Acceleration term (J_x^T)^-1 M(x) xddot of eq. (15).");
    h += html::figure(
        line_plot(gp, file, "Velocity term (paper Fig. 6)", "tau_vel (N m)", 11, "tau_vel"),
        "Velocity (Coriolis and centrifugal) term (J_x^T)^-1 c(x, xdot).");
    h += html::figure(
        line_plot(gp, file, "Actuator torques with the gravity term (paper Fig. 7)", "torque (N m)",
                  5, "tau", 14, "tau_grav"),
        "Total actuator torques tau_i (solid) and their gravity terms (J_x^T)^-1 F(x) (dashed).");
    h += html::figure(
        gp.svg_later("set title 'Condition number of J = B^-1 A'\nset xlabel 'time t (s)'\nset "
                     "ylabel 'kappa(J) (2-norm)'\n"
                     "set grid\nunset key\nplot " +
                     gp_quote(file) + " using 1:17 with lines lw 2 lc rgb '#444444'"),
        "2-norm condition number of the Jacobian over time (1 is isotropic).");
    h += html::figure(
        gp.svg_later("set title 'Link clearance (" +
                     std::string(to_string(model.params().link_layers)) +
                     " layers)'\nset xlabel 'time t (s)'\nset ylabel 'clearance (deg)'\nset grid\n"
                     "unset key\nplot " +
                     gp_quote(file) + " using 1:18 with lines lw 2 lc rgb '#000000'"),
        "The smallest geodesic distance between two links of different legs over time "
        "(docs/CONVENTIONS.md section 9; 0 where links pass through each other).");
    h = gp.draw_pending(std::move(h), jobs);
  }
  return h;
}

/// The paper's two findings checked for this design, and the radius scan.
std::string findings_section(const EvaluateResult& r) {
  const Metrics& m = r.ev.metrics;
  const PaperFindings f = paper_findings(r);
  std::string h = "<h2>Paper findings, checked for this design</h2>\n";
  h += "<h3>1. Are the actuated joint rates smooth and singularity-free? (Fig. 4)</h3>\n<p>";
  if (f.smooth_and_regular)
    h += "<span class=\"ok\">Yes.</span> ";
  else
    h += "<span class=\"bad\">No.</span> ";
  h += "Peak |thetadot| = " + fmtg(f.peak_rate, 5) +
       " rad/s, peak |thetaddot| = " + fmtg(f.peak_accel, 5) +
       " rad/s^2; the largest change of a rate between consecutive samples is " +
       fmtg(f.max_rate_step, 4) + " rad/s. The smallest serial margin |B_ii|/(sin a1 sin a2) is " +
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
    h += "<p>Where the paper's claim holds: running the same path k times faster multiplies the "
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
  return h;
}

}  // namespace

PaperFindings paper_findings(const EvaluateResult& r) {
  PaperFindings f;
  const Metrics& m = r.ev.metrics;
  f.smooth_and_regular = r.ev.feasible && m.serial_margin >= 0.1 && m.parallel_margin >= 0.1;
  f.peak_rate = r.peak_rate;
  f.peak_accel = r.peak_accel;
  f.max_rate_step = r.max_rate_step;
  if (m.split_samples > 0) {
    f.grav_over_acc = m.rms_tau_acc_Nm > 0 ? m.rms_tau_grav_Nm / m.rms_tau_acc_Nm : 0;
    f.grav_over_vel = m.rms_tau_vel_Nm > 0 ? m.rms_tau_grav_Nm / m.rms_tau_vel_Nm : 0;
    f.gravity_small = m.rms_tau_grav_Nm < m.rms_tau_acc_Nm && m.rms_tau_grav_Nm < m.rms_tau_vel_Nm;
    f.speedup_acc = std::sqrt(f.grav_over_acc);
    f.speedup_vel = std::sqrt(f.grav_over_vel);
  }
  return f;
}

std::string evaluate_report(const StudyConfig& cfg, const Model& model, const EvaluateResult& r) {
  const Metrics& m = r.ev.metrics;
  std::string h = html::head("spmopt report: " + cfg.name);
  h += "<h1>" + html::escape(cfg.name) + ": evaluation of one design</h1>\n";
  h += "<p>Inverse dynamics of the spherical 3-RRR over the prescribed orientation trajectory (" +
       std::to_string(r.samples) + " samples, t = " + fmtg(cfg.trajectory.grid.t_start) + " .. " +
       fmtg(cfg.trajectory.grid.time(r.samples - 1)) + " s, dt = " + fmtg(cfg.trajectory.grid.dt) +
       " s). " + "Conventions: docs/CONVENTIONS.md; choices: docs/MODEL.md.</p>\n";
  if (r.ev.feasible)
    h += "<p class=\"ok\">Feasible: the design follows the whole trajectory.</p>\n";
  else
    h += "<p class=\"bad\">Infeasible: " + html::escape(r.ev.infeasibility.message()) +
         ". The plots and metrics below cover the " + std::to_string(m.samples) +
         " samples before it.</p>\n";
  h += "<h2>Design</h2>\n" + html::design_table(model);
  if (cfg.paper_findings)
    h +=
        "<p class=\"note\">The seed paper gives no link or platform densities. The densities above "
        "are this "
        "config's assumptions; every torque scales linearly with them (all three together), and "
        "the "
        "split between "
        "gravity and inertial terms depends on their ratios and on the radius.</p>\n";
  h += plots_section(model, r, cfg.trajectory.grid.dt, plot_jobs(cfg.threads));
  // Paper findings: for the paper's case, or when the config asks (report.paper_findings).
  if (cfg.paper_findings) h += findings_section(r);
  h += "<h2>Metrics</h2>\n" + html::metrics_table(m, r.workspace);
  if (r.workspace)
    h += "<p>Workspace: " + std::to_string(r.workspace->samples) +
         " orientations (Halton, uniform in the Haar measure) within the tilt-and-torsion region "
         "of the config; "
         "unreachable or singular orientations count 1/kappa = 0.</p>\n";
  return h + html::footer(cfg);
}

}  // namespace spm::studies
