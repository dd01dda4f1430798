cmake_minimum_required(VERSION 3.20)
project(spmopt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Warnings as errors on the project's own targets only.
function(spm_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion -Werror)
  # GCC 12's -Wrestrict and -Warray-bounds misfire inside libstdc++'s string and map code at
  # -O2/-O3 (GCC bugs 105329, 105651): they stay off for GCC 12 only.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
     AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict -Wno-array-bounds)
  endif()
endfunction()

add_subdirectory(core)
add_subdirectory(optim)
add_subdirectory(studies)

if(SPM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
