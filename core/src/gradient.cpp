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

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "spm/gradient.hpp"

namespace spm {
namespace {

using S = DesignDual;
using V3 = Eigen::Matrix<S, 3, 1>;
using M3 = Eigen::Matrix<S, 3, 3>;

// The sample's data (orientation, rates, accelerations) carry no design derivative: products
// with them scale the derivatives (one vector operation) instead of the product rule's three.
// Each sum is in Eigen's order for the dual expressions it replaces (left to right), so the
// values are those of the templated kinematics.hpp and dynamics.hpp code.

/// R x for a plain matrix R.
inline V3 mul(const Eigen::Matrix3d& R, const V3& x) {
  V3 r;
  for (int i = 0; i < 3; ++i) r[i] = R(i, 0) * x[0] + R(i, 1) * x[1] + R(i, 2) * x[2];
  return r;
}
/// C x for a plain vector x.
inline V3 mul(const M3& C, const Eigen::Vector3d& x) {
  V3 r;
  for (int i = 0; i < 3; ++i) r[i] = C(i, 0) * x[0] + C(i, 1) * x[1] + C(i, 2) * x[2];
  return r;
}
/// a . b for a plain vector b.
inline S dot(const V3& a, const Eigen::Vector3d& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
/// a x b for a plain vector a (Eigen's cross: the same terms).
inline V3 cross(const Eigen::Vector3d& a, const V3& b) {
  return V3(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}

/// inverse_kinematics_axes for a plain orientation (fills v, w, n_prox, n_dist, cos_theta,
/// sin_theta, Bdiag, ik_status, ik_leg; not Rp).
inline void ik_axes(const ModelTpl<S>& model, DataTpl<S>& d, const Eigen::Matrix3d& Rp) {
  for (int i = 0; i < 3; ++i) d.v[i] = mul(Rp, model.v0[i]);
  d.ik_status = KinStatus::Ok;
  d.ik_leg = -1;
  for (int i = 0; i < 3; ++i) {
    const KinStatus st =
        leg_ik(model, i, d.v[i], model.mode[i], d.cos_theta[i], d.sin_theta[i], d.Bdiag[i]);
    if (st != KinStatus::Ok) {
      d.ik_status = st;
      d.ik_leg = i;
      return;
    }
    d.n_prox[i] = d.cos_theta[i] * model.x[i] + d.sin_theta[i] * model.y[i];
    d.w[i] = model.c_a1 * model.u[i] + model.s_a1 * d.n_prox[i];
    d.n_dist[i] = (d.v[i] - model.c_a2 * d.w[i]) / model.s_a2;
  }
}

/// jacobian() without J (which nothing here reads): fills A, Ainv, detA, uxw, vxu,
/// serial_measure, parallel_measure.
inline void jacobian_no_j(const ModelTpl<S>& model, DataTpl<S>& d) {
  for (int i = 0; i < 3; ++i) {
    d.A.row(i) = d.w[i].cross(d.v[i]).transpose();
    d.uxw[i] = model.u[i].cross(d.w[i]);
    d.vxu[i] = d.v[i].cross(model.u[i]);
    d.serial_measure[i] = abs(d.Bdiag[i]) / (model.s_a1 * model.s_a2);
  }
  const V3 a0 = d.A.row(0), a1 = d.A.row(1), a2 = d.A.row(2);
  d.Ainv.col(0) = a1.cross(a2);
  d.Ainv.col(1) = a2.cross(a0);
  d.Ainv.col(2) = a0.cross(a1);
  d.detA = a0.dot(d.Ainv.col(0));
  d.Ainv /= d.detA;
  d.parallel_measure = abs(d.detA) / (model.s_a2 * model.s_a2 * model.s_a2);
}

/// sum_ij (v_i dM_ij) v_j for every direction at once: kinematics.hpp's per-direction sum, lane
/// by lane in the same order (the same bits).
inline void directional(const M3& M, const Eigen::Vector3d& v, ad::detail::Lanes8& acc) {
  acc = ad::detail::Lanes8{0, 0, 0, 0, 0, 0, 0, 0};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      ad::detail::Lanes8 m;
      ad::detail::load(m, M(i, j).d);
      acc = acc + (v[i] * m) * v[j];
    }
}

/// largest_eigenvalue_sym3 of design duals (kinematics.hpp), its v^T dM v sums over the 8
/// directions as vectors: the same numbers.
inline S largest_eigenvalue(const M3& M) {
  Eigen::Matrix3d V;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) V(i, j) = M(i, j).v;
  const double lambda = largest_eigenvalue_sym3<double>(V);
  S r(lambda);
  const LargestEigenDirections e = largest_eigen_directions(V, lambda);
  if (e.separated) {
    ad::detail::Lanes8 d;
    directional(M, e.v[0], d);
    ad::detail::store(r.d, d);
    return r;
  }
  ad::detail::Lanes8 d = {0, 0, 0, 0, 0, 0, 0, 0};
  for (int j = 0; j < e.count; ++j) {
    ad::detail::Lanes8 t;
    directional(M, e.v[static_cast<std::size_t>(j)], t);
    d = d + t;
  }
  ad::detail::store(r.d, e.share * d);
  return r;
}

/// condition_number() with largest_eigenvalue above. Fills cond.
inline void condition_number_lanes(DataTpl<S>& d) {
  M3 JJt, JJt_inv;
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) {
      JJt(i, j) = JJt(j, i) = d.A.row(i).dot(d.A.row(j)) / (d.Bdiag[i] * d.Bdiag[j]);
      JJt_inv(i, j) = JJt_inv(j, i) = d.Ainv.col(i).dot(d.Ainv.col(j)) * (d.Bdiag[i] * d.Bdiag[j]);
    }
  d.cond = sqrt(largest_eigenvalue(JJt) * largest_eigenvalue(JJt_inv));
  if (d.cond < S(1)) d.cond = S(1);
}

/// What rates() leaves for the dynamics: omega x v_i and phi2dot_i thetadot_i per leg.
struct RateTerms {
  std::array<V3, 3> omega_x_v;
  std::array<S, 3> transport;  ///< phi2dot_i thetadot_i
};

/// rates() for plain omega and omegadot (fills thetadot, phi2dot, phi3dot, thetaddot, phi2ddot,
/// phi3ddot; not omega, omegadot).
inline void rates_plain(DataTpl<S>& d, const Eigen::Vector3d& omega,
                        const Eigen::Vector3d& omegadot, RateTerms& rt) {
  for (int i = 0; i < 3; ++i) {
    const S invB = S(1) / d.Bdiag[i];
    const V3 a = d.A.row(i).transpose();
    d.thetadot[i] = dot(a, omega) * invB;
    d.phi2dot[i] = dot(d.vxu[i], omega) * invB;
    d.phi3dot[i] = dot(d.uxw[i], omega) * invB;
    rt.transport[i] = d.phi2dot[i] * d.thetadot[i];
    rt.omega_x_v[i] = cross(omega, d.v[i]);
    V3 b;
    for (int c = 0; c < 3; ++c)
      b[c] = (S(omegadot[c]) - rt.transport[i] * d.uxw[i][c]) - d.phi3dot[i] * rt.omega_x_v[i][c];
    d.thetaddot[i] = a.dot(b) * invB;
    d.phi2ddot[i] = d.vxu[i].dot(b) * invB;
    d.phi3ddot[i] = d.uxw[i].dot(b) * invB;
  }
}

/// inverse_dynamics and, when `split`, dynamics_split, for a plain orientation, rates and
/// accelerations, with the terms both share computed once (the gravity moments and tau_grav's
/// projection's inputs, the platform's gyroscopic moment, the distal links' rates and their
/// inertia times them). Fills tau (and tau_acc, tau_vel, tau_grav).
inline void dynamics_plain(const ModelTpl<S>& model, DataTpl<S>& d, const PoseSample& s,
                           const RateTerms& rt, bool split) {
  const Eigen::Matrix3d& Rp = s.Rp;
  const M3& CI = model.carried_inertia;
  // detail::gravity_moments
  V3 g_P, g_p;
  std::array<V3, 3> g_d;
  {
    const V3 mg_P = model.platform_mass * model.gravity;
    const V3 mg_1 = model.proximal.mass * model.gravity;
    const V3 mg_2 = model.distal.mass * model.gravity;
    const V3 mg_L = model.payload_mass * model.gravity;
    g_P = mg_P.cross(mul(Rp, model.platform_com)) + mg_L.cross(mul(Rp, model.payload_com));
    for (int i = 0; i < 3; ++i) {
      g_d[i] = mg_2.cross(model.distal.com(d.w[i], d.n_dist[i]));
      g_p[i] = model.u[i].dot(mg_1.cross(model.proximal.com(model.u[i], d.n_prox[i])));
    }
  }
  // detail::platform_gyroscopic
  const Eigen::Vector3d Omega = Rp.transpose() * s.omega;
  const V3 gyro = cross(Omega, mul(CI, Omega));
  // inverse_dynamics
  const Eigen::Vector3d Omegadot = Rp.transpose() * s.omegadot;
  const V3 h_P = mul(Rp, V3(mul(CI, Omegadot) + gyro)) + g_P;
  std::array<V3, 3> h_d, om2, I_om2;
  V3 p;
  for (int i = 0; i < 3; ++i) {
    const V3& u = model.u[i];
    const V3& w = d.w[i];
    om2[i] = d.thetadot[i] * u + d.phi2dot[i] * w;
    const V3 om2dot = d.thetaddot[i] * u + d.phi2ddot[i] * w + rt.transport[i] * d.uxw[i];
    I_om2[i] = model.distal.inertia_times(w, d.n_dist[i], om2[i]);
    h_d[i] = model.distal.inertia_times(w, d.n_dist[i], om2dot) + om2[i].cross(I_om2[i]) + g_d[i];
    p[i] = model.proximal_axial_inertia[i] * d.thetaddot[i] + g_p[i];
  }
  d.tau = detail::project(d, h_P, h_d, p);
  if (!split) return;
  // dynamics_split: gravity
  d.tau_grav = detail::project(d, g_P, g_d, g_p);
  // acceleration
  const Eigen::Vector3d& accel = s.accel;
  V3 a_P = mul(Rp, mul(CI, Eigen::Vector3d(Rp.transpose() * accel)));
  for (int i = 0; i < 3; ++i) {
    const S invB = S(1) / d.Bdiag[i];
    const S th = dot(V3(d.A.row(i).transpose()), accel) * invB;
    const S ph2 = dot(d.vxu[i], accel) * invB;
    h_d[i] = model.distal.inertia_times(d.w[i], d.n_dist[i], V3(th * model.u[i] + ph2 * d.w[i]));
    p[i] = model.proximal_axial_inertia[i] * th;
  }
  d.tau_acc = detail::project(d, a_P, h_d, p);
  // velocity
  const Eigen::Vector3d omegadot_vel = s.omegadot - accel;
  const V3 v_P = mul(Rp, V3(mul(CI, Eigen::Vector3d(Rp.transpose() * omegadot_vel)) + gyro));
  for (int i = 0; i < 3; ++i) {
    const S invB = S(1) / d.Bdiag[i];
    const V3& u = model.u[i];
    const V3& w = d.w[i];
    const V3 tr = rt.transport[i] * d.uxw[i];
    V3 b;
    for (int c = 0; c < 3; ++c)
      b[c] = (S(omegadot_vel[c]) - tr[c]) - d.phi3dot[i] * rt.omega_x_v[i][c];
    const S th = d.A.row(i).dot(b) * invB;
    const S ph2 = d.vxu[i].dot(b) * invB;
    const V3 om2dot = th * u + ph2 * w + tr;
    h_d[i] = model.distal.inertia_times(w, d.n_dist[i], om2dot) + om2[i].cross(I_om2[i]);
    p[i] = model.proximal_axial_inertia[i] * th;
  }
  d.tau_vel = detail::project(d, v_P, h_d, p);
}

/// The body shared by both copies: as the double path's evaluate_sample, in design duals.
inline void sample_body(const ModelTpl<DesignDual>& model, const PoseSample& s,
                        const EvalOptions& opts, TrajectoryGradient& out, std::size_t k,
                        const GradientRequest& want) {
  // One workspace per thread, kept between samples: a fresh DataTpl zero-fills about 150 duals
  // (10 kB) per sample. Every field read below is written first for this sample.
  thread_local DataTpl<S> d(model);
  ik_axes(model, d, s.Rp);
  if (d.ik_status != KinStatus::Ok) {
    // Outside the precondition (a trajectory evaluate_trajectory found feasible): NaN in every
    // entry of the sample, never the axes an earlier sample left in d.
    const S nan = nan_dual();
    out.tau[k] = out.serial[k] = out.thetadot[k] = V3::Constant(nan);
    out.tau_acc[k] = out.tau_vel[k] = out.tau_grav[k] = V3::Constant(nan);
    out.cond[k] = out.parallel[k] = out.link_clearance_deg[k] = out.power[k] = nan;
    out.split[k] = 0;
    return;
  }
  out.link_clearance_deg[k] = want.clearance ? link_clearance(model, d).degrees() : nan_dual();
  jacobian_no_j(model, d);
  condition_number_lanes(d);
  RateTerms rt;
  rates_plain(d, s.omega, s.omegadot, rt);
  const bool split = want.split && split_defined_at(s, opts);
  dynamics_plain(model, d, s, rt, split);
  out.tau[k] = d.tau;
  out.serial[k] = d.serial_measure;
  out.thetadot[k] = d.thetadot;
  out.cond[k] = d.cond;
  out.parallel[k] = d.parallel_measure;
  S p(0);
  for (int i = 0; i < 3; ++i) p += abs(d.tau[i] * d.thetadot[i]);
  out.power[k] = p;
  if (split) {
    out.tau_acc[k] = d.tau_acc;
    out.tau_vel[k] = d.tau_vel;
    out.tau_grav[k] = d.tau_grav;
    out.split[k] = 1;
  } else {
    const S none = want.split ? S(0) : nan_dual();
    out.tau_acc[k] = out.tau_vel[k] = out.tau_grav[k] = V3::Constant(none);
    out.split[k] = 0;
  }
}

/// The baseline copy, everything inlined.
[[gnu::flatten]] void sample_baseline(const ModelTpl<DesignDual>& model, const PoseSample& s,
                                      const EvalOptions& opts, TrajectoryGradient& out,
                                      std::size_t k, const GradientRequest& want) {
  sample_body(model, s, opts, out, k, want);
}

/// The AVX-512 copy, everything inlined (so no AVX-512 code leaves this function).
[[gnu::flatten, gnu::target("avx512f,avx512dq,avx512vl,avx512bw")]] void sample_avx512(
    const ModelTpl<DesignDual>& model, const PoseSample& s, const EvalOptions& opts,
    TrajectoryGradient& out, std::size_t k, const GradientRequest& want) {
  sample_body(model, s, opts, out, k, want);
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
                                GradientIsa isa, const GradientRequest& want) {
  if (isa == GradientIsa::Avx512) {
    if (!has_avx512())
      throw std::invalid_argument(
          "trajectory_gradient: GradientIsa::Avx512 on a CPU without AVX-512");
    sample_avx512(model, s, opts, out, k, want);
  } else {
    sample_baseline(model, s, opts, out, k, want);
  }
}

}  // namespace spm
