# solvers: two floors around the backends.
#   base/    under every backend: the report, the options, the guard that
#            opens and closes a solve, the Newton iteration and the linear
#            solves it shares (ppcm_solver_base).
#   newton/, ceres/, ipopt/, nlopt/: one backend library each, with one
#            public header of factories; a library's own headers stay in
#            its .cpp files. No backend includes another backend or drive/.
#            ceres/, ipopt/ and nlopt/ are optional (PPCM_WITH_CERES, ...).
#   drive/   over the backends: the registry, continuation, pose tracking,
#            the inverse pipeline and multistart (ppcm::solvers).
ppcm_add_library(ppcm_solver_base solver_base base/include
  base/src/solve_report.cpp
  base/src/backend_options.cpp
  base/src/newton.cpp
  base/src/dense_newton_system.cpp
  base/src/inverse_verdict.cpp
  base/src/deflation.cpp
)
target_link_libraries(ppcm_solver_base PUBLIC ppcm::problems)

ppcm_add_library(ppcm_solver_newton solver_newton newton/include
  newton/structured_forward_system.cpp
  newton/inverse_newton.cpp
  newton/newton_backends.cpp
  newton/energy_descent.cpp
)
target_link_libraries(ppcm_solver_newton PUBLIC ppcm_solver_base)

# The optional backends; PPCM_HAVE_<NAME> tells the registry which were built.
set(backends ppcm_solver_newton)
set(have_backends)
foreach(backend CERES IPOPT NLOPT)
  if(PPCM_WITH_${backend})
    string(TOLOWER ${backend} dir)
    add_subdirectory(${dir})
    list(APPEND backends ppcm_solver_${dir})
    list(APPEND have_backends PPCM_HAVE_${backend})
  endif()
endforeach()

ppcm_add_library(ppcm_solvers solvers drive/include
  drive/src/registry.cpp
  drive/src/continuation.cpp
  drive/src/forward_solve.cpp
  drive/src/inverse_solve.cpp
  drive/src/multistart.cpp
  drive/src/modes.cpp
  drive/src/path.cpp
  drive/src/bordered_factor.cpp
  drive/src/chart_walker.cpp
  drive/src/chart_refinement.cpp
  drive/src/redundancy_sampling.cpp
  drive/src/global_search.cpp
  drive/src/stiffness_range.cpp
  drive/src/inverse_tracking.cpp
  drive/src/stiffness_targets.cpp
)
target_link_libraries(ppcm_solvers PUBLIC ppcm_solver_base PRIVATE ${backends})
target_compile_definitions(ppcm_solvers PRIVATE ${have_backends})
