find_package(NLopt REQUIRED)
find_package(TBB REQUIRED)
find_package(Pagmo REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

add_library(spm_optim STATIC
  src/design_space.cpp
  src/nlp.cpp
  src/nlopt_solver.cpp
  src/ipopt_solver.cpp
  src/problem.cpp
  src/design_problem.cpp
  src/capture.cpp
  src/multistart.cpp
  src/pareto.cpp
  src/pareto_methods.cpp
  src/pagmo_loader.cpp
  src/design_pareto.cpp)
add_library(spm::optim ALIAS spm_optim)
target_include_directories(spm_optim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spm_optim PUBLIC spm::core TBB::tbb ${CMAKE_DL_LIBS} PRIVATE NLopt::nlopt
                                       PkgConfig::IPOPT)
# pagmo (NSGA-II, hypervolume) in a module loaded on first use (src/pagmo_module.hpp): linking
# libpagmo costs every process about 60 ms at start. Built with spm_optim, found where the build
# put it (SPM_PAGMO_MODULE), beside the program or in ../lib.
add_library(spm_pagmo MODULE src/pagmo_module.cpp)
target_link_libraries(spm_pagmo PRIVATE Pagmo::pagmo)
set_target_properties(spm_pagmo PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}
                                           CXX_VISIBILITY_PRESET hidden)
spm_warnings(spm_pagmo)
add_dependencies(spm_optim spm_pagmo)
target_compile_definitions(spm_optim PRIVATE SPM_PAGMO_MODULE="$<TARGET_FILE:spm_pagmo>")
# Ipopt's pkg-config cflags carry -DHAVE_CSTDDEF, which its headers need; PkgConfig::IPOPT
# brings them. Its headers are third-party: include them as system headers.
get_target_property(_ipopt_inc PkgConfig::IPOPT INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(spm_optim SYSTEM PRIVATE ${_ipopt_inc})
spm_warnings(spm_optim)
