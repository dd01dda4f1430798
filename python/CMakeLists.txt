# The Python module (python/spmopt: the package, _spmopt: its native part), over the same
# libraries as the spmopt command. Built for Debian's python3 (/usr/bin/python3, where Debian's
# python3-numpy and python3-pandas are), into build/python: `PYTHONPATH=build/python python3`.
pybind11_add_module(_spmopt MODULE spmopt_module.cpp)
target_link_libraries(_spmopt PRIVATE spm::studies)
spm_warnings(_spmopt)
set_target_properties(_spmopt PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/spmopt)
# The package's Python files beside the module, copied at build time.
add_custom_target(spmopt_python ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/python/spmopt
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/spmopt/__init__.py
          ${PROJECT_BINARY_DIR}/python/spmopt/__init__.py
  COMMENT "spmopt Python package"
  VERBATIM)
add_dependencies(_spmopt spmopt_python)
