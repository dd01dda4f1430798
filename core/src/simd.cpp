#include "spm/simd.hpp"

#include <cstdlib>
#include <string_view>

namespace spm {

const char* to_string(SimdIsa isa) {
  switch (isa) {
    case SimdIsa::Auto:
      return "auto";
    case SimdIsa::Scalar:
      return "scalar";
    case SimdIsa::Sse2:
      return "sse2";
    case SimdIsa::Avx2:
      return "avx2";
    case SimdIsa::Avx512:
      return "avx512";
  }
  return "unknown";
}

const std::vector<SimdIsa>& available_simd_isas() {
  static const std::vector<SimdIsa> isas = [] {
    std::vector<SimdIsa> r{SimdIsa::Scalar};
#if defined(SPM_HAVE_SIMD_X86)
    __builtin_cpu_init();
    r.push_back(SimdIsa::Sse2);  // the x86-64 baseline
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) r.push_back(SimdIsa::Avx2);
    // simd_avx512.cpp is compiled with -mavx512f -mavx2 -mfma.
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2") &&
        __builtin_cpu_supports("fma"))
      r.push_back(SimdIsa::Avx512);
#endif
    return r;
  }();
  return isas;
}

namespace {
bool available(SimdIsa isa) {
  for (SimdIsa a : available_simd_isas())
    if (a == isa) return true;
  return false;
}

SimdIsa auto_isa() {
  static const SimdIsa isa = [] {
    if (const char* env = std::getenv("SPM_SIMD")) {
      const std::string_view v(env);
      for (SimdIsa a : available_simd_isas())
        if (v == to_string(a)) return a;
    }
    return available_simd_isas().back();
  }();
  return isa;
}
}  // namespace

SimdIsa resolve_simd_isa(SimdIsa isa) {
  if (isa == SimdIsa::Auto) return auto_isa();
  return available(isa) ? isa : SimdIsa::Scalar;
}

int simd_lanes(SimdIsa isa) {
  switch (isa) {
    case SimdIsa::Sse2:
      return 2;
    case SimdIsa::Avx2:
      return 4;
    case SimdIsa::Avx512:
      return 8;
    default:
      return 1;
  }
}

namespace simd {
void evaluate_block(SimdIsa isa, const ModelConsts& m, Block& b, int n, bool split) {
  switch (isa) {
#if defined(SPM_HAVE_SIMD_X86)
    case SimdIsa::Sse2:
      return evaluate_block_sse2(m, b, n, split);
    case SimdIsa::Avx2:
      return evaluate_block_avx2(m, b, n, split);
    case SimdIsa::Avx512:
      return evaluate_block_avx512(m, b, n, split);
#endif
    default:
      break;
  }
  for (int k = 0; k < kBlock; ++k) b.ok[k] = 0;  // no kernel: every sample to the scalar path
  (void)m;
  (void)n;
  (void)split;
}
}  // namespace simd

}  // namespace spm
