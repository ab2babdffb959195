find_package(NLopt REQUIRED)
add_library(ppcm_solver_nlopt nlopt_backend.cpp)
target_include_directories(ppcm_solver_nlopt PUBLIC ${PROJECT_SOURCE_DIR}/solvers/include)
target_link_libraries(ppcm_solver_nlopt PUBLIC ppcm::problems PRIVATE NLopt::nlopt)
