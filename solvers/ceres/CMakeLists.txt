find_package(Ceres REQUIRED)
ppcm_add_library(ppcm_solver_ceres solver_ceres include ceres_backend.cpp ceres_inverse.cpp)
target_link_libraries(ppcm_solver_ceres PUBLIC ppcm_solver_base PRIVATE Ceres::ceres)
