#!/usr/bin/env bash
# Quick start, step 2: the same set-up, then the whole test suite with ctest.
#
#   ./test.sh             Release build in build/, every test, then a short libFuzzer run over
#                         config parsing and the trajectory CSV reader (clang, build-fuzz/):
#                         SPM_FUZZ_SECONDS per target (default 60; 0 skips it).
#   ./test.sh --sanitize  ASan+UBSan build in build-asan/ and every test; then a TSan build in
#                         build-tsan/ and the tests that run parallel code (SPM_TSAN=0 skips).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh

mode=normal
case "${1:-}" in
  "") ;;
  --sanitize) mode=sanitize ;;
  -h | --help)
    sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'
    exit 0
    ;;
  *)
    echo "test.sh: unknown argument '$1' (use --sanitize, or nothing)" >&2
    exit 2
    ;;
esac

spm_install_packages
jobs=$(nproc)

# ThreadSanitizer's share of the suite (ctest -R / -E): test_optim's multi-start (TBB),
# thread-count and Pareto-method tests, and test_studies' spmopt runs of sweep, optimize and
# Pareto configs. Serial tests (core, CSV, bad-config corpus) gain nothing from TSan. The
# default Pareto study (40 s in Release) is left to ASan: ParetoFrontIsFeasible... runs the
# same parallel Pareto code on a smaller front. So is the Pareto kill-and-resume test (355 s
# under TSan, the slowest of the set): the store's concurrent writers are TSan's in the
# optimize and sweep kill-and-resume tests, the parallel Pareto methods in Spmopt.ParetoFront...
SPM_TSAN_TESTS='^(Optimize|Pareto|ParetoMethods|Faults|Journal|Store)\.|^Spmopt\.(AtlasSweep|OneParameterSweep|OptimizeStudies|OptimizeIsReproducible|StudiesWithNothingToPlot|EvaluationBudget|ParetoFront|ThreeObjectivePareto)'
SPM_TSAN_EXCLUDE='^Spmopt\.DefaultParetoStudy|^Store\.ParetoResumedAfterSigkill'

# spm_fuzz SECONDS: builds the libFuzzer targets with clang in build-fuzz/ and runs each for
# SECONDS from the committed seeds (tests/fuzz/corpus/*), writing new inputs to
# build-fuzz/corpus/ only. Any crash, leak, timeout or sanitizer report fails test.sh.
spm_fuzz() {
  local seconds=$1
  if [ "$seconds" = 0 ]; then
    echo "fuzz: skipped (SPM_FUZZ_SECONDS=0)"
    return 0
  fi
  local cxx=""
  for c in clang++-14 clang++; do
    if command -v "$c" >/dev/null 2>&1; then
      cxx=$(command -v "$c")
      break
    fi
  done
  if [ -z "$cxx" ]; then
    echo "fuzz: skipped: clang++ not found (install the clang and libclang-rt-14-dev packages)"
    return 0
  fi
  spm_build build-fuzz -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DSPM_FUZZ=ON --target fuzz_config fuzz_csv
  local supp=$PWD/tests/sanitizers
  local target max_len log rc
  for target in config csv; do
    [ "$target" = config ] && max_len=8192 || max_len=16384
    mkdir -p "build-fuzz/corpus/$target" "build-fuzz/artifacts"
    log=build-fuzz/fuzz_$target.log
    echo "fuzz: fuzz_$target for ${seconds} s (log: $log)"
    rc=0
    ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0" \
      UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      "build-fuzz/tests/fuzz/fuzz_$target" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=2048 -max_len="$max_len" -dict="tests/fuzz/$target.dict" \
      -artifact_prefix="build-fuzz/artifacts/$target-" -print_final_stats=1 \
      "build-fuzz/corpus/$target" "tests/fuzz/corpus/$target" >"$log" 2>&1 || rc=$?
    grep -aE '^#[0-9]+[[:space:]]+DONE|^stat::number_of_executed_units|^stat::peak_rss_mb' "$log" || true
    if [ "$rc" -ne 0 ]; then
      tail -n 60 "$log"
      echo "fuzz: fuzz_$target FAILED (exit $rc); reproducer(s):" >&2
      grep -aEo 'Test unit written to [^ ]+' "$log" | sed 's/^Test unit written to /  /' >&2 || true
      echo "reproduce: build-fuzz/tests/fuzz/fuzz_$target REPRODUCER" >&2
      return 1
    fi
  done
}

if [ "$mode" = sanitize ]; then
  # Sanitizer options and suppressions (tests/sanitizers/*.supp) come with each test's ctest
  # ENVIRONMENT property (tests/CMakeLists.txt), so a plain ctest in these folders is the same.
  spm_build build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPM_SANITIZE="address;undefined" \
    -DSPM_BUILD_BENCHMARKS=OFF
  ctest --test-dir build-asan --output-on-failure --parallel "$jobs"

  # ThreadSanitizer over the tests that exercise parallel code (multi-start, sweeps, Pareto
  # methods, thread-count reproducibility, the study store's concurrent writers, kill and
  # resume, the spmopt runs of sweep/optimize/pareto configs). The parallel loops run on
  # std::threads in this build (optim/parallel.hpp): uninstrumented libtbb would hide its
  # synchronization from TSan.
  if [ "${SPM_TSAN:-1}" = 0 ]; then
    echo "tsan: skipped (SPM_TSAN=0)"
    exit 0
  fi
  spm_build build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPM_SANITIZE=thread \
    -DSPM_BUILD_BENCHMARKS=OFF --target test_optim test_studies spmopt
  ctest --test-dir build-tsan --output-on-failure --parallel "$jobs" -R "$SPM_TSAN_TESTS" \
    -E "$SPM_TSAN_EXCLUDE"
  exit 0
fi

spm_build build
ctest --test-dir build --output-on-failure --parallel "$jobs"
spm_fuzz "${SPM_FUZZ_SECONDS:-60}"
