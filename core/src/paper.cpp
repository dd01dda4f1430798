#include "spm/paper.hpp"

#include <numbers>

namespace spm {

DesignParams paper_design() {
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

}  // namespace spm
