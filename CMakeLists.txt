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
# Sanitizers on the project's own targets (compile and link), e.g. "address;undefined" or
# "thread". System libraries stay uninstrumented. ./test.sh --sanitize builds build-asan and
# build-tsan with it.
set(SPM_SANITIZE "" CACHE STRING "Sanitizers for the project's targets: address;undefined, thread")
# GCC's ASan use-after-scope poisoning and UBSan's alignment check cost 8x and 3x on the
# Eigen fixed-size code (measured, GCC 12, -O2): without them the ASan+UBSan suite fits CI's
# time. ON keeps both (much slower).
option(SPM_SANITIZE_FULL "Keep ASan use-after-scope and UBSan alignment checks" OFF)
# libFuzzer targets (clang only, tests/fuzz): the libraries get fuzzer-no-link plus ASan and
# UBSan, the fuzz programs -fsanitize=fuzzer; tests, benchmarks and spmopt are not built.
option(SPM_FUZZ "Build only the libFuzzer targets (needs clang)" OFF)
if(SPM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SPM_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  set(SPM_BUILD_TESTS OFF)
  set(SPM_BUILD_BENCHMARKS OFF)
  if(NOT SPM_SANITIZE)
    set(SPM_SANITIZE "address;undefined")
  endif()
endif()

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
  spm_sanitize(${target})
endfunction()

# SPM_SANITIZE and SPM_FUZZ instrumentation, per target (called by spm_warnings, so on every
# project target). Any report aborts the program (-fno-sanitize-recover=all).
function(spm_sanitize target)
  set(flags)
  if(SPM_SANITIZE)
    list(JOIN SPM_SANITIZE "," list)
    list(APPEND flags -fsanitize=${list} -fno-omit-frame-pointer -fno-sanitize-recover=all)
    # GCC's manual: "sanitizers tend to increase the rate of false positive warnings, most
    # notably those around -Wmaybe-uninitialized" (here inside libstdc++'s <regex>). The normal
    # build keeps the warning; only instrumented GCC builds drop it.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
    endif()
    if(NOT SPM_SANITIZE_FULL AND NOT SPM_FUZZ)
      if("address" IN_LIST SPM_SANITIZE)
        list(APPEND flags -fno-sanitize-address-use-after-scope)
      endif()
      if("undefined" IN_LIST SPM_SANITIZE)
        list(APPEND flags -fno-sanitize=alignment)
      endif()
    endif()
  endif()
  if(SPM_FUZZ)
    list(APPEND flags -fsanitize=fuzzer-no-link)
  endif()
  if(flags)
    target_compile_options(${target} PRIVATE ${flags})
    target_link_options(${target} PRIVATE ${flags})
  endif()
endfunction()

# The Python module (python/): on when pybind11 and Debian's python3 are found, off in the
# sanitizer and fuzz builds (an instrumented module cannot load into an uninstrumented python).
option(SPM_WITH_PYTHON "Build the Python module (pybind11)" ON)
if(SPM_WITH_PYTHON AND NOT SPM_SANITIZE AND NOT SPM_FUZZ)
  # Debian's interpreter, whatever else is first on PATH (pyenv): its dist-packages hold
  # python3-numpy, python3-pandas and python3-pytest.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
  if(NOT (Python3_FOUND AND pybind11_FOUND))
    message(STATUS "spmopt: the Python module is off (no pybind11 or python3 development files)")
    set(SPM_WITH_PYTHON OFF)
  endif()
else()
  set(SPM_WITH_PYTHON OFF)
endif()
if(SPM_WITH_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the static libraries go into the module too
endif()

add_subdirectory(core)
add_subdirectory(optim)
add_subdirectory(studies)
if(SPM_WITH_PYTHON)
  add_subdirectory(python)
endif()

if(SPM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(SPM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
