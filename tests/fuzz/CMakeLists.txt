# libFuzzer targets (SPM_FUZZ=ON, clang): the libraries they link are built with
# fuzzer-no-link, ASan and UBSan by spm_sanitize; the targets themselves link libFuzzer's main.
function(spm_fuzz name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE spm::studies)
  # Relative trajectory files in fuzzed configs resolve against the test data (read only).
  target_compile_definitions(${name} PRIVATE
                             SPM_FUZZ_BASE_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  spm_warnings(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

spm_fuzz(fuzz_config fuzz_config.cpp)
spm_fuzz(fuzz_csv fuzz_csv.cpp)
