// The vectorized per-sample kernel (spm/simd.hpp), written once for a lane type B (an xsimd
// batch of doubles). Included by simd_sse2.cpp, simd_avx2.cpp and simd_avx512.cpp, each compiled
// with its instruction set's flags, inside a namespace of its own (SPM_SIMD_NS): no function
// here is shared between them, so the linker cannot hand AVX-512 code to a baseline caller.
// Every formula is the scalar one of kinematics.hpp and dynamics.hpp, written in the same order
// (Eigen's products may still associate differently: the lanes agree with the scalar path to
// rounding, not to the bit); no Eigen here (its inline functions would be compiled with these
// flags).
#ifndef SPM_SIMD_NS
#error "define SPM_SIMD_NS and SPM_SIMD_ARCH before including simd_kernel.hpp"
#endif

// xsimd 8.1's two non-template inline functions (cos's argument reduction) would be emitted by
// each kernel file with its own flags and merged by the linker: renamed per file (evaluate()
// below is flattened besides).
#define SPM_SIMD_CAT2(a, b) a##b
#define SPM_SIMD_CAT(a, b) SPM_SIMD_CAT2(a, b)
#define __ieee754_rem_pio2 SPM_SIMD_CAT(__ieee754_rem_pio2_, SPM_SIMD_NS)
#define __kernel_rem_pio2 SPM_SIMD_CAT(__kernel_rem_pio2_, SPM_SIMD_NS)
#include <xsimd/xsimd.hpp>
#undef __ieee754_rem_pio2
#undef __kernel_rem_pio2

#include "spm/simd.hpp"

namespace spm::simd::SPM_SIMD_NS {
namespace {

using B = xsimd::batch<double, SPM_SIMD_ARCH>;
using M = xsimd::batch_bool<double, SPM_SIMD_ARCH>;
constexpr int kLanes = static_cast<int>(B::size);
static_assert(kBlock % kLanes == 0);

/// A near-double largest eigenvalue: the scalar path takes its eigensolver below -1 + 1e-6;
/// lanes below this (a superset) go to the scalar path.
constexpr double kNearDoubleFallback = 2e-6;
/// The lanes' numbers differ from the scalar path's by rounding (a few ulp of the terms that
/// make them). Left to the scalar path: an IK discriminant within kMargin of its terms of its
/// threshold (for the serial measure: sqrt(disc) / (s_a1 s_a2) >= tol, i.e. disc >= (tol s_a1
/// s_a2)^2, whose rounding is that of disc), a parallel measure within kMargin relative plus
/// kAbsMargin absolute of its tolerance (|det A| / s_a2^3 is a triple product of vectors of
/// length s_a2: its rounding is about 10 eps absolute, whatever the tolerance).
constexpr double kMargin = 1e-9;
constexpr double kAbsMargin = 1e-12;

struct V3 {
  B x, y, z;
};
inline V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(const B& s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline V3 operator/(const V3& a, const B& s) { return {a.x / s, a.y / s, a.z / s}; }
inline B dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline V3 bc(const double (&v)[3]) { return {B(v[0]), B(v[1]), B(v[2])}; }

/// Row-major 3x3 of lanes.
struct M3 {
  B a[3][3];
  V3 operator*(const V3& v) const {
    return {a[0][0] * v.x + a[0][1] * v.y + a[0][2] * v.z,
            a[1][0] * v.x + a[1][1] * v.y + a[1][2] * v.z,
            a[2][0] * v.x + a[2][1] * v.y + a[2][2] * v.z};
  }
  V3 tmul(const V3& v) const {  ///< transpose times v
    return {a[0][0] * v.x + a[1][0] * v.y + a[2][0] * v.z,
            a[0][1] * v.x + a[1][1] * v.y + a[2][1] * v.z,
            a[0][2] * v.x + a[1][2] * v.y + a[2][2] * v.z};
  }
};

/// The model's constants broadcast to lanes.
struct Consts {
  B c_a1, s_a1, c_a2, s_a2;
  V3 u[3], x[3], y[3], v0[3], mg_P, mg_1, mg_2, mg_L, platform_com, payload_com;
  B mode[3], pai[3];
  M3 CI;
  B prox_com_e, prox_com_n, d_a, d_com_e, d_com_n, d_k, d_see, d_snn, d_sen;
  B serial_tol, parallel_tol, sa1sa2, sa2_cubed;
  explicit Consts(const ModelConsts& m)
      : c_a1(m.c_a1),
        s_a1(m.s_a1),
        c_a2(m.c_a2),
        s_a2(m.s_a2),
        mg_P(bc(m.mg_P)),
        mg_1(bc(m.mg_1)),
        mg_2(bc(m.mg_2)),
        mg_L(bc(m.mg_L)),
        platform_com(bc(m.platform_com)),
        payload_com(bc(m.payload_com)),
        prox_com_e(m.prox_com_e),
        prox_com_n(m.prox_com_n),
        d_a(m.dist_a),
        d_com_e(m.dist_com_e),
        d_com_n(m.dist_com_n),
        d_k(m.dist_k),
        d_see(m.dist_s_ee),
        d_snn(m.dist_s_nn),
        d_sen(m.dist_s_en),
        serial_tol(m.serial_tol),
        parallel_tol(m.parallel_tol),
        sa1sa2(m.sa1sa2),
        sa2_cubed(m.sa2_cubed) {
    for (int i = 0; i < 3; ++i) {
      u[i] = bc(m.u[i]);
      x[i] = bc(m.x[i]);
      y[i] = bc(m.y[i]);
      v0[i] = bc(m.v0[i]);
      mode[i] = B(m.mode[i]);
      pai[i] = B(m.proximal_axial_inertia[i]);
      for (int j = 0; j < 3; ++j) CI.a[i][j] = B(m.carried_inertia[i][j]);
    }
  }
  /// ArcTpl::inertia_times of the distal link.
  V3 distal_inertia_times(const V3& e, const V3& n, const V3& v) const {
    const B ex = dot(e, v), nx = dot(n, v);
    return d_k * ((d_a * v - (d_see * ex + d_sen * nx) * e) - (d_snn * nx + d_sen * ex) * n);
  }
};

/// What the kernel keeps of one group of lanes.
struct Lanes {
  M3 Rp;
  V3 omega, omegadot, v[3], w[3], n_prox[3], n_dist[3], uxw[3], vxu[3], a[3], c[3];
  B Bd[3], detA, thetadot[3], phi2dot[3], phi3dot[3], thetaddot[3], phi2ddot[3];
};

/// largest_eigenvalue_sym3's closed form; `near_double` marks lanes for the scalar path.
inline B largest_eigenvalue(const B (&m)[3][3], M& near_double) {
  const B q = ((m[0][0] + m[1][1]) + m[2][2]) / B(3.0);
  const B p1 = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
  const B d0 = m[0][0] - q, d1 = m[1][1] - q, d2 = m[2][2] - q;
  const B p2 = d0 * d0 + d1 * d1 + d2 * d2 + B(2.0) * p1;
  const M positive = p2 > B(0.0);
  const B p = xsimd::sqrt(xsimd::select(positive, p2, B(6.0)) / B(6.0));
  const B b00 = d0, b11 = d1, b22 = d2;
  const B b01 = m[0][1], b02 = m[0][2], b10 = m[1][0], b12 = m[1][2], b20 = m[2][0], b21 = m[2][1];
  // Eigen's 3x3 determinant: m00 (m11 m22 - m12 m21) - m01 (m10 m22 - m12 m20) + m02 (...)
  const B det =
      b00 * (b11 * b22 - b21 * b12) - b10 * (b01 * b22 - b21 * b02) + b20 * (b01 * b12 - b11 * b02);
  B r = det / (B(2.0) * p * p * p);
  r = xsimd::select(r > B(1.0), B(1.0), r);
  r = xsimd::select(r < B(-1.0), B(-1.0), r);
  near_double = near_double || (positive && r < B(-1.0 + kNearDoubleFallback));
  const B lam = q + B(2.0) * p * xsimd::cos(xsimd::acos(r) / B(3.0));
  return xsimd::select(positive, lam, q);
}

/// detail::project.
inline void project(const Lanes& L, const V3& h_P, const V3 (&h_d)[3], const B (&p)[3],
                    B (&tau)[3]) {
  V3 q = h_P;
  for (int i = 0; i < 3; ++i) q = q + (h_d[i] - (dot(L.v[i], h_d[i]) / L.Bd[i]) * L.uxw[i]);
  for (int i = 0; i < 3; ++i) tau[i] = L.Bd[i] * dot(L.c[i], q) + p[i];
}

inline V3 load3(const double (*col)[kBlock], int k) {
  return {B::load_aligned(&col[0][k]), B::load_aligned(&col[1][k]), B::load_aligned(&col[2][k])};
}
inline void store3(double (*col)[kBlock], int k, const V3& v) {
  v.x.store_aligned(&col[0][k]);
  v.y.store_aligned(&col[1][k]);
  v.z.store_aligned(&col[2][k]);
}
inline void store(double (*col)[kBlock], int k, const B (&v)[3]) {
  for (int j = 0; j < 3; ++j) v[j].store_aligned(&col[j][k]);
}

/// One group of kLanes lanes starting at column k.
inline void lanes(const Consts& C, Block& b, int k, bool split) {
  Lanes L;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) L.Rp.a[r][c] = B::load_aligned(&b.in[kRp + 3 * c + r][k]);
  L.omega = load3(&b.in[kOmega], k);
  L.omegadot = load3(&b.in[kOmegadot], k);
  M bad(false);
  // inverse_kinematics_axes
  B ct[3], st[3];
  for (int i = 0; i < 3; ++i) {
    L.v[i] = L.Rp * C.v0[i];
    const B a = C.s_a1 * dot(C.x[i], L.v[i]);
    const B bb = C.s_a1 * dot(C.y[i], L.v[i]);
    const B c = C.c_a1 * dot(C.u[i], L.v[i]) - C.c_a2;
    const B r2 = a * a + bb * bb;
    const B disc = r2 - c * c;
    const B slack = B(kMargin) * (r2 + c * c);
    const B serial_edge = C.serial_tol * C.sa1sa2;
    // Certainly a root (disc > 0) and certainly above the serial tolerance.
    const M certain = disc > slack && disc > serial_edge * serial_edge + slack;
    bad = bad || !certain;
    const B s = xsimd::sqrt(xsimd::select(certain, disc, B(1.0)));
    const B m = C.mode[i];
    ct[i] = (-a * c + m * bb * s) / r2;
    st[i] = (-bb * c - m * a * s) / r2;
    L.Bd[i] = m * s;
    L.n_prox[i] = ct[i] * C.x[i] + st[i] * C.y[i];
    L.w[i] = C.c_a1 * C.u[i] + C.s_a1 * L.n_prox[i];
    L.n_dist[i] = (L.v[i] - C.c_a2 * L.w[i]) / C.s_a2;
  }
  // jacobian
  B serial[3];
  for (int i = 0; i < 3; ++i) {
    L.a[i] = cross(L.w[i], L.v[i]);
    L.uxw[i] = cross(C.u[i], L.w[i]);
    L.vxu[i] = cross(L.v[i], C.u[i]);
    serial[i] = xsimd::abs(L.Bd[i]) / C.sa1sa2;
    bad = bad || !(serial[i] > C.serial_tol * B(1.0 + kMargin) && serial[i] > B(0.0));
  }
  V3 c0 = cross(L.a[1], L.a[2]), c1 = cross(L.a[2], L.a[0]), c2 = cross(L.a[0], L.a[1]);
  L.detA = dot(L.a[0], c0);
  L.c[0] = c0 / L.detA;
  L.c[1] = c1 / L.detA;
  L.c[2] = c2 / L.detA;
  const B parallel = xsimd::abs(L.detA) / C.sa2_cubed;
  bad = bad || !(parallel > C.parallel_tol * B(1.0 + kMargin) + B(kAbsMargin));
  // condition_number
  B JJt[3][3], JJti[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) {
      JJt[i][j] = JJt[j][i] = dot(L.a[i], L.a[j]) / (L.Bd[i] * L.Bd[j]);
      JJti[i][j] = JJti[j][i] = dot(L.c[i], L.c[j]) * (L.Bd[i] * L.Bd[j]);
    }
  M near_double(false);
  B cond =
      xsimd::sqrt(largest_eigenvalue(JJt, near_double) * largest_eigenvalue(JJti, near_double));
  cond = xsimd::select(cond < B(1.0), B(1.0), cond);
  bad = bad || near_double;
  // rates
  for (int i = 0; i < 3; ++i) {
    const B invB = B(1.0) / L.Bd[i];
    L.thetadot[i] = dot(L.a[i], L.omega) * invB;
    L.phi2dot[i] = dot(L.vxu[i], L.omega) * invB;
    L.phi3dot[i] = dot(L.uxw[i], L.omega) * invB;
    const V3 bv = (L.omegadot - (L.phi2dot[i] * L.thetadot[i]) * L.uxw[i]) -
                  L.phi3dot[i] * cross(L.omega, L.v[i]);
    L.thetaddot[i] = dot(L.a[i], bv) * invB;
    L.phi2ddot[i] = dot(L.vxu[i], bv) * invB;
  }
  // gravity_moments
  const V3 g_P = cross(C.mg_P, L.Rp * C.platform_com) + cross(C.mg_L, L.Rp * C.payload_com);
  V3 g_d[3];
  B g_p[3];
  for (int i = 0; i < 3; ++i) {
    g_d[i] = cross(C.mg_2, C.d_com_e * L.w[i] + C.d_com_n * L.n_dist[i]);
    g_p[i] = dot(C.u[i], cross(C.mg_1, C.prox_com_e * C.u[i] + C.prox_com_n * L.n_prox[i]));
  }
  // inverse_dynamics
  const V3 Omega = L.Rp.tmul(L.omega);
  const V3 gyro = cross(Omega, C.CI * Omega);
  const V3 Omegadot = L.Rp.tmul(L.omegadot);
  const V3 h_P = L.Rp * (C.CI * Omegadot + gyro) + g_P;
  V3 h_d[3];
  B p[3], tau[3];
  V3 om2[3], I_om2[3];
  for (int i = 0; i < 3; ++i) {
    om2[i] = L.thetadot[i] * C.u[i] + L.phi2dot[i] * L.w[i];
    const V3 transport = (L.phi2dot[i] * L.thetadot[i]) * L.uxw[i];
    const V3 om2dot = (L.thetaddot[i] * C.u[i] + L.phi2ddot[i] * L.w[i]) + transport;
    I_om2[i] = C.distal_inertia_times(L.w[i], L.n_dist[i], om2[i]);
    h_d[i] =
        (C.distal_inertia_times(L.w[i], L.n_dist[i], om2dot) + cross(om2[i], I_om2[i])) + g_d[i];
    p[i] = C.pai[i] * L.thetaddot[i] + g_p[i];
  }
  project(L, h_P, h_d, p, tau);
  M finite = xsimd::isfinite(cond);
  for (int i = 0; i < 3; ++i)
    finite = finite && xsimd::isfinite(tau[i]) && xsimd::isfinite(L.thetadot[i]);
  if (split) {
    B t_grav[3], t_acc[3], t_vel[3];
    project(L, g_P, g_d, g_p, t_grav);
    // acceleration
    const V3 accel = load3(&b.in[kAccel], k);
    V3 hP = L.Rp * (C.CI * L.Rp.tmul(accel));
    V3 hd[3];
    B pp[3];
    for (int i = 0; i < 3; ++i) {
      const B invB = B(1.0) / L.Bd[i];
      const B th = dot(L.a[i], accel) * invB;
      const B ph2 = dot(L.vxu[i], accel) * invB;
      hd[i] = C.distal_inertia_times(L.w[i], L.n_dist[i], th * C.u[i] + ph2 * L.w[i]);
      pp[i] = C.pai[i] * th;
    }
    project(L, hP, hd, pp, t_acc);
    // velocity
    const V3 omegadot_vel = L.omegadot - accel;
    hP = L.Rp * (C.CI * L.Rp.tmul(omegadot_vel) + gyro);
    for (int i = 0; i < 3; ++i) {
      const B invB = B(1.0) / L.Bd[i];
      const V3 transport = (L.phi2dot[i] * L.thetadot[i]) * L.uxw[i];
      const V3 bv = (omegadot_vel - transport) - L.phi3dot[i] * cross(L.omega, L.v[i]);
      const B th = dot(L.a[i], bv) * invB;
      const B ph2 = dot(L.vxu[i], bv) * invB;
      const V3 om2dot = (th * C.u[i] + ph2 * L.w[i]) + transport;
      hd[i] = C.distal_inertia_times(L.w[i], L.n_dist[i], om2dot) + cross(om2[i], I_om2[i]);
      pp[i] = C.pai[i] * th;
    }
    project(L, hP, hd, pp, t_vel);
    for (int i = 0; i < 3; ++i)
      finite = finite && xsimd::isfinite(t_acc[i]) && xsimd::isfinite(t_grav[i]);
    store(&b.out[kTauAcc], k, t_acc);
    store(&b.out[kTauVel], k, t_vel);
    store(&b.out[kTauGrav], k, t_grav);
  }
  bad = bad || !finite;
  for (int i = 0; i < 3; ++i) {
    store3(&b.out[kV + 3 * i], k, L.v[i]);
    store3(&b.out[kW + 3 * i], k, L.w[i]);
    store3(&b.out[kNProx + 3 * i], k, L.n_prox[i]);
    store3(&b.out[kNDist + 3 * i], k, L.n_dist[i]);
    store3(&b.out[kUxw + 3 * i], k, L.uxw[i]);
  }
  store(&b.out[kCosTheta], k, ct);
  store(&b.out[kSinTheta], k, st);
  store(&b.out[kBdiag], k, L.Bd);
  store(&b.out[kSerial], k, serial);
  parallel.store_aligned(&b.out[kParallel][k]);
  L.detA.store_aligned(&b.out[kDetA][k]);
  cond.store_aligned(&b.out[kCond][k]);
  store(&b.out[kThetadot], k, L.thetadot);
  store(&b.out[kThetaddot], k, L.thetaddot);
  store(&b.out[kTau], k, tau);
  xsimd::select(bad, B(0.0), B(1.0)).store_aligned(&b.ok[k]);
}

}  // namespace

/// The kernel over the first n columns (rounded up to whole lane groups). Flattened: every
/// function it calls is inlined into it, so it calls no out-of-line copy that another kernel
/// file (another instruction set) could also emit and the linker keep instead (checked by
/// KernelObjects.CallNoSharedFunction).
[[gnu::flatten]] void evaluate(const ModelConsts& m, Block& b, int n, bool split) {
  const Consts C(m);
  for (int k = 0; k < n; k += kLanes) lanes(C, b, k, split);
}

}  // namespace spm::simd::SPM_SIMD_NS
