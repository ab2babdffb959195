# solvers: two floors around the backends.
#   base/    under every backend: the report, the options, the guard that
#            opens and closes a solve, the Newton iteration and the linear
#            solves it shares (ppcm_solver_base).
#   newton/, ceres/, ipopt/, nlopt/: one backend library each, with one
#            public header of factories; a library's own headers stay in
#            its .cpp files. No backend includes another backend or drive/.
#   drive/   over the backends: the registry, continuation, pose tracking,
#            the inverse pipeline and multistart (ppcm::solvers).
add_library(ppcm_solver_base
  base/src/solve_report.cpp
  base/src/backend_options.cpp
  base/src/newton.cpp
  base/src/dense_newton_system.cpp
  base/src/inverse_verdict.cpp
  base/src/deflation.cpp
)
target_include_directories(ppcm_solver_base PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/base/include)
target_link_libraries(ppcm_solver_base PUBLIC ppcm::problems)

add_library(ppcm_solver_newton
  newton/structured_forward_system.cpp
  newton/limb_elimination.cpp
  newton/inverse_newton.cpp
  newton/newton_backends.cpp
  newton/energy_descent.cpp
)
target_include_directories(ppcm_solver_newton PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/newton/include)
target_link_libraries(ppcm_solver_newton PUBLIC ppcm_solver_base)

add_subdirectory(ceres)
add_subdirectory(ipopt)
add_subdirectory(nlopt)

add_library(ppcm_solvers
  drive/src/registry.cpp
  drive/src/continuation.cpp
  drive/src/forward_solve.cpp
  drive/src/inverse_solve.cpp
  drive/src/multistart.cpp
  drive/src/modes.cpp
  drive/src/path.cpp
  drive/src/chart_walker.cpp
  drive/src/chart_refinement.cpp
  drive/src/redundancy_sampling.cpp
  drive/src/global_search.cpp
  drive/src/stiffness_range.cpp
  drive/src/inverse_tracking.cpp
  drive/src/stiffness_targets.cpp
)
add_library(ppcm::solvers ALIAS ppcm_solvers)
target_include_directories(ppcm_solvers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/drive/include)
target_link_libraries(ppcm_solvers PUBLIC ppcm_solver_base
                      PRIVATE ppcm_solver_newton ppcm_solver_ceres ppcm_solver_ipopt ppcm_solver_nlopt)
