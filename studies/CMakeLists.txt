find_package(nlohmann_json 3.10 REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)

add_library(spm_studies STATIC
  src/csv_trajectory.cpp
  src/config.cpp
  src/design_source.cpp
  src/export_design.cpp
  src/compare.cpp
  src/json_reader.cpp
  src/output.cpp
  src/plot.cpp
  src/report.cpp
  src/report_evaluate.cpp
  src/report_sweep.cpp
  src/report_optimize.cpp
  src/report_pareto.cpp
  src/report_explore.cpp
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
  src/store_codec.cpp
  src/cluster.cpp)
add_library(spm::studies ALIAS spm_studies)
target_include_directories(spm_studies PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spm_studies PUBLIC spm::optim spm::core nlohmann_json::nlohmann_json TBB::tbb
                                  PRIVATE SQLite::SQLite3)
# JSON-pointer paths in nlohmann-json's own errors; PUBLIC, so every translation unit that
# includes the JSON headers through this library defines it the same way (ODR).
target_compile_definitions(spm_studies PUBLIC SPM_VERSION="${PROJECT_VERSION}" JSON_DIAGNOSTICS=1)
spm_warnings(spm_studies)
# Studies across MPI ranks (spm/studies/cluster.hpp): on when Open MPI is found, the tool
# builds and works without it.
find_package(MPI COMPONENTS CXX QUIET)
option(SPM_WITH_MPI "Spread studies over MPI ranks (mpirun)" ${MPI_CXX_FOUND})
if(SPM_WITH_MPI)
  if(NOT MPI_CXX_FOUND)
    message(FATAL_ERROR "SPM_WITH_MPI is ON but MPI was not found (Debian: libopenmpi-dev)")
  endif()
  target_link_libraries(spm_studies PUBLIC MPI::MPI_CXX)
  target_compile_definitions(spm_studies PRIVATE SPM_HAVE_MPI=1)
endif()
message(STATUS "spmopt: MPI ${SPM_WITH_MPI}")

add_executable(spmopt src/spmopt_main.cpp)
target_link_libraries(spmopt PRIVATE spm::studies CLI11::CLI11)
set_target_properties(spmopt PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
spm_warnings(spmopt)
