find_package(NLopt REQUIRED)
add_library(ppcm_solver_nlopt nlopt_backend.cpp nlopt_inverse.cpp)
target_include_directories(ppcm_solver_nlopt PUBLIC ${PROJECT_SOURCE_DIR}/solvers/include)
# nlopt-global walks the solution set with the Gauss-Newton inverse backend.
target_link_libraries(ppcm_solver_nlopt PUBLIC ppcm_solver_report ppcm_solver_newton PRIVATE NLopt::nlopt)
