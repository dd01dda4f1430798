add_library(spm_core STATIC src/model.cpp src/trajectory.cpp src/evaluate.cpp src/workspace.cpp
                            src/paper.cpp src/metric_table.cpp src/simd.cpp src/gradient.cpp)
add_library(spm::core ALIAS spm_core)
target_include_directories(spm_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spm_core PUBLIC Eigen3::Eigen)
target_compile_features(spm_core PUBLIC cxx_std_20)
spm_warnings(spm_core)

# The vectorized kernel (spm/simd.hpp), on x86-64 with xsimd: one translation unit per
# instruction set, each with its own flags; the processor's best is picked at run time
# (SPM_SIMD=scalar|sse2|avx2|avx512 overrides it), so the library runs on any x86-64. The
# kernels keep the scalar path's order of operations (-ffp-contract=off: no fused multiply-add).
find_path(XSIMD_INCLUDE_DIR xsimd/xsimd.hpp)
if(XSIMD_INCLUDE_DIR AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(spm_core PRIVATE src/simd_sse2.cpp src/simd_avx2.cpp src/simd_avx512.cpp)
  target_include_directories(spm_core PRIVATE ${XSIMD_INCLUDE_DIR})
  target_compile_definitions(spm_core PRIVATE SPM_HAVE_SIMD_X86)
  # Optimized in every build type: at -O0 the kernels' xsimd helpers stay out of line, where the
  # linker could merge them across instruction sets (KernelObjects.CallNoSharedFunction).
  set_source_files_properties(src/simd_sse2.cpp src/simd_avx2.cpp src/simd_avx512.cpp
                              PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;$<$<CONFIG:Debug>:-O2>")
  set_property(SOURCE src/simd_avx2.cpp APPEND PROPERTY COMPILE_OPTIONS -mavx2 -mfma)
  set_property(SOURCE src/simd_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS -mavx512f -mavx2 -mfma)
  # GCC 12's avx512fintrin.h trips its own -Wuninitialized (_mm512_undefined_pd, GCC bug
  # 105593): off for this file only.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    set_property(SOURCE src/simd_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS -Wno-uninitialized
                                                                            -Wno-maybe-uninitialized)
  endif()
  message(STATUS "spm_core: vectorized kernels sse2, avx2, avx512 (xsimd ${XSIMD_INCLUDE_DIR})")
else()
  message(STATUS "spm_core: no vectorized kernel (needs xsimd on x86-64): the scalar path only")
endif()

# The gradient's two copies (baseline and AVX-512, src/gradient.cpp) give the same bits only
# without fused multiply-adds, which clang would otherwise form by default.
set_property(SOURCE src/gradient.cpp APPEND PROPERTY COMPILE_OPTIONS -ffp-contract=off)
