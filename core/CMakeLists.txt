add_library(spm_core STATIC src/model.cpp src/trajectory.cpp src/evaluate.cpp src/workspace.cpp
                            src/paper.cpp src/metric_table.cpp src/gradient.cpp)
add_library(spm::core ALIAS spm_core)
target_include_directories(spm_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spm_core PUBLIC Eigen3::Eigen)
target_compile_features(spm_core PUBLIC cxx_std_20)
spm_warnings(spm_core)
