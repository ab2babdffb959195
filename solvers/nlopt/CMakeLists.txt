find_package(NLopt REQUIRED)
add_library(ppcm_solver_nlopt nlopt_backend.cpp nlopt_inverse.cpp)
target_include_directories(ppcm_solver_nlopt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ppcm_solver_nlopt PUBLIC ppcm_solver_base PRIVATE NLopt::nlopt)
