find_package(NLopt REQUIRED)
ppcm_add_library(ppcm_solver_nlopt solver_nlopt include nlopt_backend.cpp nlopt_inverse.cpp)
target_link_libraries(ppcm_solver_nlopt PUBLIC ppcm_solver_base PRIVATE NLopt::nlopt)
