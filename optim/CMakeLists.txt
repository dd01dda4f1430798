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
  src/multistart.cpp
  src/pareto.cpp
  src/pareto_methods.cpp
  src/design_pareto.cpp)
add_library(spm::optim ALIAS spm_optim)
target_include_directories(spm_optim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(spm_optim PUBLIC spm::core TBB::tbb PRIVATE NLopt::nlopt PkgConfig::IPOPT Pagmo::pagmo)
# Ipopt's pkg-config cflags carry -DHAVE_CSTDDEF, which its headers need; PkgConfig::IPOPT
# brings them. Its headers are third-party: include them as system headers.
get_target_property(_ipopt_inc PkgConfig::IPOPT INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(spm_optim SYSTEM PRIVATE ${_ipopt_inc})
spm_warnings(spm_optim)
