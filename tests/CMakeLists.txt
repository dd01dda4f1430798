find_package(GTest REQUIRED)
include(GoogleTest)

function(spm_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE spm::studies spm::core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE SPM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  spm_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

spm_test(test_core
  core/test_model.cpp
  core/test_mass.cpp
  core/test_kinematics.cpp
  core/test_dynamics.cpp
  core/test_trajectory.cpp
  core/test_evaluate.cpp)

spm_test(test_studies
  studies/test_csv_trajectory.cpp
  studies/test_spmopt.cpp
  studies/test_store.cpp)
add_dependencies(test_studies spmopt)
find_package(SQLite3 REQUIRED)
target_link_libraries(test_studies PRIVATE SQLite::SQLite3)
target_compile_definitions(test_studies PRIVATE SPM_SPMOPT="$<TARGET_FILE:spmopt>"
                                                SPM_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")

spm_test(test_optim
  optim/test_solvers.cpp
  optim/test_design_problem.cpp
  optim/test_optimize.cpp
  optim/test_pareto.cpp
  optim/test_pareto_methods.cpp
  optim/test_faults.cpp
  optim/test_journal.cpp)
target_link_libraries(test_optim PRIVATE spm::optim)
