// The vectorized kernel (simd_kernel.hpp) for avx512; core/CMakeLists.txt gives this file its
// flags.
#define SPM_SIMD_NS avx512
#define SPM_SIMD_ARCH xsimd::avx512f
#include "simd_kernel.hpp"

namespace spm::simd {
void evaluate_block_avx512(const ModelConsts& m, Block& b, int n, bool split) {
  avx512::evaluate(m, b, n, split);
}
}  // namespace spm::simd
