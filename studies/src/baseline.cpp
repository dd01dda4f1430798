#include "spm/studies/baseline.hpp"

#include <cstdio>
#include <numbers>
#include <ostream>
#include <string>

namespace spm::studies {

DesignParams paper_baseline_design() {
  constexpr double deg = std::numbers::pi / 180.0;
  DesignParams p;
  p.alpha1 = 90 * deg;
  p.alpha2 = 90 * deg;
  p.beta = 45 * deg;
  p.gamma = 30 * deg;
  p.radius = 1.0;
  p.rho1 = p.rho2 = p.rhoP = 1.0;
  p.gravity = Eigen::Vector3d(0, 0, -9.81);
  p.mode = {1, 1, 1};
  return p;
}

TimeGrid paper_time_grid() { return TimeGrid{0.0, 6.5, 0.01}; }

namespace {
std::string line(const char* fmt, double a) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a);
  return buf;
}
std::string line3(const char* fmt, const Eigen::Vector3d& v) {
  char buf[200];
  std::snprintf(buf, sizeof buf, fmt, v[0], v[1], v[2]);
  return buf;
}
}  // namespace

void print_evaluation(std::ostream& os, const Model& model, const Evaluation& ev,
                      const TimeSeries& s) {
  constexpr double deg = 180.0 / std::numbers::pi;
  const auto& p = model.params();
  os << "design: alpha1 " << p.alpha1 * deg << " deg, alpha2 " << p.alpha2 * deg << " deg, beta "
     << p.beta * deg << " deg, gamma " << p.gamma * deg << " deg, R " << p.radius << " m\n";
  os << "densities (assumed, not in the paper): proximal " << p.rho1 << " kg/m, distal " << p.rho2
     << " kg/m, platform " << p.rhoP << " kg/m^3; working modes [" << p.mode[0] << ", " << p.mode[1]
     << ", " << p.mode[2] << "]\n";
  os << line("masses: proximal link %.6f kg, ", model.proximal.mass)
     << line("distal link %.6f kg, ", model.distal.mass)
     << line("platform %.6f kg, ", model.platform_mass)
     << line("moving total %.6f kg\n", model.moving_mass);
  const Metrics& m = ev.metrics;
  if (ev.feasible)
    os << "feasible over all " << m.samples << " samples\n";
  else
    os << "INFEASIBLE: " << ev.infeasibility.message() << " (after " << m.samples
       << " feasible samples)\n";
  os << line("  peak torque          %12.6f N m   ", m.peak_torque_Nm)
     << line3("per joint [%.6f, %.6f, %.6f]\n", m.peak_torque_per_joint_Nm)
     << line("  RMS torque           %12.6f N m   ", m.rms_torque_Nm)
     << line3("per joint [%.6f, %.6f, %.6f]\n", m.rms_torque_per_joint_Nm)
     << line("  RMS acc / vel / grav %12.6f", m.rms_tau_acc_Nm) << line(" / %.6f", m.rms_tau_vel_Nm)
     << line(" / %.6f N m", m.rms_tau_grav_Nm)
     << line("  (gravity share %.4f)\n", m.gravity_rms_share)
     << line("  condition number     %12.6f .. ", m.min_cond) << line("%.6f", m.max_cond)
     << line("   mean 1/kappa %.6f\n", m.mean_inverse_cond)
     << line("  actuator energy      %12.6f J\n", m.energy_J)
     << line("  serial margin        %12.6f      ", m.serial_margin)
     << line("parallel margin %.6f\n", m.parallel_margin)
     << line("  peak joint rate      %12.6f rad/s\n", m.peak_thetadot_rad_per_s);
  if (s.t.empty()) return;
  os << "    t_s   thetadot1   thetadot2   thetadot3        tau1        tau2        tau3    cond\n";
  const std::size_t step = s.t.size() > 10 ? s.t.size() / 10 : 1;
  for (std::size_t k = 0; k < s.t.size(); k += step) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%7.2f %11.6f %11.6f %11.6f %11.6f %11.6f %11.6f %7.4f\n",
                  s.t[k], s.thetadot[k][0], s.thetadot[k][1], s.thetadot[k][2], s.tau[k][0],
                  s.tau[k][1], s.tau[k][2], s.cond[k]);
    os << buf;
  }
}

}  // namespace spm::studies
