find_package(nlohmann_json 3.10 REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)

add_library(spm_studies STATIC
  src/csv_trajectory.cpp
  src/config.cpp
  src/json_reader.cpp
  src/output.cpp
  src/plot.cpp
  src/report.cpp
  src/report_evaluate.cpp
  src/report_sweep.cpp
  src/report_optimize.cpp
  src/report_pareto.cpp
  src/html.cpp
  src/csv_writers.cpp
  src/series_summary.cpp
  src/study_json.cpp
  src/finish.cpp
  src/run.cpp
  src/evaluate_study.cpp
  src/sweep_study.cpp
  src/optimize_study.cpp
  src/pareto_study.cpp
  src/signals.cpp
  src/store.cpp
  src/store_codec.cpp)
add_library(spm::studies ALIAS spm_studies)
target_include_directories(spm_studies PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spm_studies PUBLIC spm::optim spm::core nlohmann_json::nlohmann_json TBB::tbb
                                  PRIVATE SQLite::SQLite3)
# JSON-pointer paths in nlohmann-json's own errors; PUBLIC, so every translation unit that
# includes the JSON headers through this library defines it the same way (ODR).
target_compile_definitions(spm_studies PUBLIC SPM_VERSION="${PROJECT_VERSION}" JSON_DIAGNOSTICS=1)
spm_warnings(spm_studies)

add_executable(spmopt src/spmopt_main.cpp)
target_link_libraries(spmopt PRIVATE spm::studies CLI11::CLI11)
set_target_properties(spmopt PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
spm_warnings(spmopt)
