// The vectorized kernel (simd_kernel.hpp) for avx2; core/CMakeLists.txt gives this file its flags.
#define SPM_SIMD_NS avx2
#define SPM_SIMD_ARCH xsimd::fma3<xsimd::avx2>
#include "simd_kernel.hpp"

namespace spm::simd {
void evaluate_block_avx2(const ModelConsts& m, Block& b, int n, bool split) {
  avx2::evaluate(m, b, n, split);
}
}  // namespace spm::simd
