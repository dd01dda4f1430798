// The vectorized kernel (simd_kernel.hpp) for sse2; core/CMakeLists.txt gives this file its flags.
#define SPM_SIMD_NS sse2
#define SPM_SIMD_ARCH xsimd::sse2
#include "simd_kernel.hpp"

namespace spm::simd {
void evaluate_block_sse2(const ModelConsts& m, Block& b, int n, bool split) {
  sse2::evaluate(m, b, n, split);
}
}  // namespace spm::simd
