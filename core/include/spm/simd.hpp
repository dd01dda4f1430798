// Vectorized per-sample evaluation (docs/CONVENTIONS.md sections 3 and 5, the formulas of
// kinematics.hpp and dynamics.hpp): the same inverse kinematics, Jacobian, condition number,
// rates, torques and split, several samples at a time in SIMD lanes (structure of arrays over
// samples). The scalar evaluate_sample stays the reference: a lane the kernel cannot settle
// with certainty (infeasible, near a tolerance, near a double eigenvalue, non-finite) is
// flagged and evaluate_trajectory evaluates that sample with the scalar path.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace spm {

/// The instruction set of the vectorized kernel. Auto: the best the processor supports, or the
/// one the environment variable SPM_SIMD names (scalar, sse2, avx2, avx512). Scalar: the
/// reference path, one sample at a time.
enum class SimdIsa { Auto, Scalar, Sse2, Avx2, Avx512 };
const char* to_string(SimdIsa isa);  ///< "auto", "scalar", "sse2", "avx2", "avx512"
/// The instruction sets this build has a kernel for and this processor runs (Scalar first).
const std::vector<SimdIsa>& available_simd_isas();
/// Auto resolved: SPM_SIMD when set to an available one, else the best available. Other ISAs
/// are returned as they are when available, Scalar when not.
SimdIsa resolve_simd_isa(SimdIsa isa);
/// Lanes per register: 1, 2, 4, 8.
int simd_lanes(SimdIsa isa);

namespace simd {

/// Samples per kernel call.
inline constexpr int kBlock = 32;

/// The model's constants the kernel reads, as plain doubles (vectors x, y, z).
struct ModelConsts {
  double c_a1, s_a1, c_a2, s_a2;
  double u[3][3], x[3][3], y[3][3], v0[3][3];
  double mode[3];
  double mg_P[3], mg_1[3], mg_2[3], mg_L[3];  ///< m g of platform, proximal, distal, payload
  double platform_com[3], payload_com[3];
  double carried_inertia[3][3];  ///< [row][col]
  double proximal_axial_inertia[3];
  double prox_com_e, prox_com_n;
  double dist_a, dist_com_e, dist_com_n, dist_k, dist_s_ee, dist_s_nn, dist_s_en;
  double serial_tol, parallel_tol;
  double sa1sa2, sa2_cubed;  ///< s_a1 s_a2 and s_a2^3, formed as the scalar path forms them
};

/// Inputs, one column per sample (structure of arrays).
enum In : int {
  kRp = 0,         ///< 9 entries, column-major
  kOmega = 9,      ///< 3
  kOmegadot = 12,  ///< 3
  kAccel = 15,     ///< 3
  kInCount = 18
};

/// Outputs, one column per sample. Leg-indexed vectors are [leg][xyz].
enum Out : int {
  kV = 0,           ///< 9: v_i
  kW = 9,           ///< 9: w_i
  kNProx = 18,      ///< 9
  kNDist = 27,      ///< 9
  kUxw = 36,        ///< 9: u_i x w_i
  kCosTheta = 45,   ///< 3
  kSinTheta = 48,   ///< 3
  kBdiag = 51,      ///< 3
  kSerial = 54,     ///< 3
  kParallel = 57,   ///< 1
  kDetA = 58,       ///< 1
  kCond = 59,       ///< 1
  kThetadot = 60,   ///< 3
  kThetaddot = 63,  ///< 3
  kTau = 66,        ///< 3
  kTauAcc = 69,     ///< 3
  kTauVel = 72,     ///< 3
  kTauGrav = 75,    ///< 3
  kOutCount = 78
};

/// One block: inputs, outputs, and per lane whether the kernel settled it (1) or the scalar
/// path must evaluate that sample (0).
struct Block {
  alignas(64) double in[kInCount][kBlock];
  alignas(64) double out[kOutCount][kBlock];
  alignas(64) double ok[kBlock];
};

/// Evaluates samples 0..n-1 of `b` (n <= kBlock; the rest of the columns are padding the
/// caller fills with a valid sample) with `isa` (not Auto, not Scalar). Fills every output and
/// b.ok. `split`: compute tau_acc, tau_vel, tau_grav.
void evaluate_block(SimdIsa isa, const ModelConsts& m, Block& b, int n, bool split);

// The kernels, one per instruction set, each compiled with its own flags (simd_*.cpp).
void evaluate_block_sse2(const ModelConsts& m, Block& b, int n, bool split);
void evaluate_block_avx2(const ModelConsts& m, Block& b, int n, bool split);
void evaluate_block_avx512(const ModelConsts& m, Block& b, int n, bool split);

}  // namespace simd
}  // namespace spm
