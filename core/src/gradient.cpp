// The per-sample part of trajectory_gradient, compiled twice: for the baseline x86-64 target and,
// through GCC's target attribute on one flattened function, for AVX-512 (the 8 derivative lanes
// of a DesignDual in one register). Selected at run time by __builtin_cpu_supports. Only the two
// flattened functions carry the AVX-512 target: everything they call is inlined into them, and
// the out-of-line template instances this file emits are baseline code like every other file's,
// so the linker can merge them safely.
//
// No contraction into fused multiply-adds (which AVX-512 has and GCC's C++ allows by default),
// and no SLP vectorization, whose add-sub pattern makes fused ones even so (GCC 12, seen in
// Eigen's eigensolver): both copies must give the same numbers to the bit, and the values the
// double path's. The derivative lanes are explicit vectors (spm/ad.hpp), not the vectorizer's.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("fp-contract=off", "no-tree-slp-vectorize")
#endif

#include <stdexcept>

#include "spm/gradient.hpp"

namespace spm {
namespace {

/// The body shared by both copies: as the double path's evaluate_sample, in design duals.
inline void sample_body(const ModelTpl<DesignDual>& model, const PoseSample& s,
                        const EvalOptions& opts, TrajectoryGradient& out, std::size_t k) {
  using S = DesignDual;
  using V3 = Eigen::Matrix<S, 3, 1>;
  DataTpl<S> d(model);
  inverse_kinematics_axes(model, d, s.Rp.template cast<S>());
  out.link_clearance_deg[k] = link_clearance(model, d).degrees();
  jacobian(model, d);
  condition_number(model, d);
  rates(model, d, s.omega.template cast<S>(), s.omegadot.template cast<S>());
  inverse_dynamics(model, d);
  out.tau[k] = d.tau;
  out.serial[k] = d.serial_measure;
  out.thetadot[k] = d.thetadot;
  out.cond[k] = d.cond;
  out.parallel[k] = d.parallel_measure;
  S p(0);
  for (int i = 0; i < 3; ++i) p += abs(d.tau[i] * d.thetadot[i]);
  out.power[k] = p;
  if (split_defined_at(s, opts)) {
    dynamics_split(model, d, s.accel.template cast<S>());
    out.tau_acc[k] = d.tau_acc;
    out.tau_vel[k] = d.tau_vel;
    out.tau_grav[k] = d.tau_grav;
    out.split[k] = 1;
  } else {
    out.tau_acc[k] = out.tau_vel[k] = out.tau_grav[k] = V3::Zero();
    out.split[k] = 0;
  }
}

/// The baseline copy, everything inlined.
[[gnu::flatten]] void sample_baseline(const ModelTpl<DesignDual>& model, const PoseSample& s,
                                      const EvalOptions& opts, TrajectoryGradient& out,
                                      std::size_t k) {
  sample_body(model, s, opts, out, k);
}

/// The AVX-512 copy, everything inlined (so no AVX-512 code leaves this function).
[[gnu::flatten, gnu::target("avx512f,avx512dq,avx512vl,avx512bw")]] void sample_avx512(
    const ModelTpl<DesignDual>& model, const PoseSample& s, const EvalOptions& opts,
    TrajectoryGradient& out, std::size_t k) {
  sample_body(model, s, opts, out, k);
}

/// Whether this CPU (and its OS) runs AVX-512F, DQ, VL and BW code.
bool has_avx512() {
  static const bool yes = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                          __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
  return yes;
}

}  // namespace

GradientIsa best_gradient_isa() {
  return has_avx512() ? GradientIsa::Avx512 : GradientIsa::Baseline;
}

void trajectory_gradient_sample(const ModelTpl<DesignDual>& model, const PoseSample& s,
                                const EvalOptions& opts, TrajectoryGradient& out, std::size_t k,
                                GradientIsa isa) {
  if (isa == GradientIsa::Avx512) {
    if (!has_avx512())
      throw std::invalid_argument(
          "trajectory_gradient: GradientIsa::Avx512 on a CPU without AVX-512");
    sample_avx512(model, s, opts, out, k);
  } else {
    sample_baseline(model, s, opts, out, k);
  }
}

}  // namespace spm
