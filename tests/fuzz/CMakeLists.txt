# libFuzzer targets (SPM_FUZZ=ON, clang): the libraries they link are built with
# fuzzer-no-link, ASan and UBSan by spm_sanitize; the targets themselves link libFuzzer's main.
#
# spm_fuzz(NAME SOURCE SEED_DIRS...): SEED_DIRS are the repository's own inputs the target
# reads as seeds besides corpus/<NAME without fuzz_> (seed_dirs.hpp), in place of copies.
function(spm_fuzz name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE spm::studies)
  # Relative trajectory files in fuzzed configs resolve against tests/data/bad (read only), as
  # load_config resolves them for the bad configs there.
  list(JOIN ARGN ":" seed_dirs)
  target_compile_definitions(${name} PRIVATE
                             SPM_FUZZ_BASE_DIR="${PROJECT_SOURCE_DIR}/tests/data/bad"
                             SPM_FUZZ_SEED_DIRS="${seed_dirs}")
  spm_warnings(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

spm_fuzz(fuzz_config fuzz_config.cpp ${PROJECT_SOURCE_DIR}/tests/data/bad
         ${PROJECT_SOURCE_DIR}/configs)
spm_fuzz(fuzz_csv fuzz_csv.cpp ${PROJECT_SOURCE_DIR}/tests/data)

# Replay: every seed (corpus/X and the seed directories) once through its target, no
# mutation (-runs=0), under ASan/UBSan with test.sh's options: `ctest --test-dir
# build-fuzz/tests/fuzz` (SPM_FUZZ turns the GoogleTest suite off, so these are the only tests
# and testing is enabled here). libFuzzer's output directory comes first, an empty one in the
# build tree, so nothing is written to the sources.
enable_testing()
set(_supp ${PROJECT_SOURCE_DIR}/tests/sanitizers)
foreach(target config csv)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/replay_${target})
  file(MAKE_DIRECTORY ${out})
  add_test(NAME FuzzReplay.${target}
           COMMAND fuzz_${target} -runs=0 -timeout=10 -rss_limit_mb=2048 ${out}
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(
    FuzzReplay.${target}
    PROPERTIES TIMEOUT 600
               ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=1;LSAN_OPTIONS=suppressions=${_supp}/lsan.supp:print_suppressions=0;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1"
  )
endforeach()
