# Problem definition, NLopt and Ipopt adapters, multi-start and multi-objective (later issues).
add_library(spm_optim INTERFACE)
add_library(spm::optim ALIAS spm_optim)
target_link_libraries(spm_optim INTERFACE spm::core)
