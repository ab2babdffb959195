find_package(Ceres REQUIRED)
add_library(ppcm_solver_ceres ceres_backend.cpp ceres_inverse.cpp)
target_include_directories(ppcm_solver_ceres PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ppcm_solver_ceres PUBLIC ppcm_solver_base PRIVATE Ceres::ceres)
