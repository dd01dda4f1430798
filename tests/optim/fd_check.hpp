// Shared by the optimizer tests: the design problem's exact derivatives against Richardson
// central differences of its own values.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "spm/optim/problem.hpp"

namespace spm::optim {

/// Central differences of eval over z, Richardson-extrapolated (h, h/2): O(h^4).
inline void fd_gradient(DesignProblem& p, const std::vector<double>& z, std::vector<double>& gf,
                        std::vector<double>& J) {
  const int n = p.n(), m = p.m();
  gf.assign(n, 0);
  J.assign(static_cast<std::size_t>(m) * n, 0);
  auto diff = [&](int j, double h, std::vector<double>& df, std::vector<double>& dg) {
    std::vector<double> zp = z, zm = z, gp(m), gm(m);
    zp[j] += h;
    zm[j] -= h;
    double fp, fm;
    ASSERT_TRUE(p.eval(zp.data(), fp, gp.data()));
    ASSERT_TRUE(p.eval(zm.data(), fm, gm.data()));
    df.assign(1, (fp - fm) / (2 * h));
    dg.resize(m);
    for (int r = 0; r < m; ++r) dg[r] = (gp[r] - gm[r]) / (2 * h);
  };
  for (int j = 0; j < n; ++j) {
    std::vector<double> f1, g1, f2, g2;
    diff(j, 1e-4, f1, g1);
    diff(j, 5e-5, f2, g2);
    gf[j] = (4 * f2[0] - f1[0]) / 3;
    for (int r = 0; r < m; ++r) J[static_cast<std::size_t>(r) * n + j] = (4 * g2[r] - g1[r]) / 3;
  }
}

/// The AD gradient and Jacobian at z against Richardson central differences: truncation ~h^4,
/// rounding ~1e-16/h = 1e-12, so 1e-6 relative (to max(1, |derivative|)) per entry.
inline void expect_exact_gradients(DesignProblem& p, const std::vector<double>& z,
                                   const std::string& label) {
  std::vector<double> gf(p.n()), J(static_cast<std::size_t>(p.m()) * p.n()), fgf, fJ;
  ASSERT_TRUE(p.gradient(z.data(), gf.data(), J.data()));
  fd_gradient(p, z, fgf, fJ);
  for (int j = 0; j < p.n(); ++j)
    EXPECT_NEAR(gf[j], fgf[j], 1e-6 * std::max(1.0, std::abs(fgf[j]))) << label << " df/dz" << j;
  double worst = 0;
  for (std::size_t k = 0; k < J.size(); ++k)
    worst = std::max(worst, std::abs(J[k] - fJ[k]) / std::max(1.0, std::abs(fJ[k])));
  EXPECT_LT(worst, 1e-6) << label << " (" << p.m() << " rows)";
}

}  // namespace spm::optim
