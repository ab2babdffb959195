# solvers: one folder per backend; each includes its library only in its
# .cpp files. ppcm_solver_report is what they all share (the report);
# ppcm_solvers adds the registry, the continuation and the inverse
# orchestration on top of them.
add_library(ppcm_solver_report common/solve_report.cpp common/backend_options.cpp)
target_include_directories(ppcm_solver_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ppcm_solver_report PUBLIC ppcm::problems)

add_library(ppcm_solver_newton
  newton/newton.cpp
  newton/dense_newton_system.cpp
  newton/structured_forward_system.cpp
  newton/limb_elimination.cpp
  newton/inverse_newton.cpp
  newton/newton_backends.cpp
)
target_include_directories(ppcm_solver_newton PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ppcm_solver_newton PUBLIC ppcm_solver_report)

add_subdirectory(ceres)
add_subdirectory(ipopt)
add_subdirectory(nlopt)

add_library(ppcm_solvers
  common/registry.cpp
  common/forward_solve.cpp
  common/inverse_solve.cpp
)
add_library(ppcm::solvers ALIAS ppcm_solvers)
target_include_directories(ppcm_solvers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ppcm_solvers PUBLIC ppcm_solver_report PRIVATE ppcm_solver_newton ppcm_solver_ceres ppcm_solver_ipopt ppcm_solver_nlopt)
