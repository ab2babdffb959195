find_package(benchmark REQUIRED)

# Most take their backends from the registry; the two studies that name
# an optional backend are built only with it.

# Forward solve time per backend, segments and start (Google Benchmark).
add_executable(ppcm_forward_benchmarks forward_benchmarks.cpp)
target_link_libraries(ppcm_forward_benchmarks PRIVATE ppcm::solvers benchmark::benchmark)

# Success rate and agreement of each backend over seeded random inputs.
add_executable(ppcm_convergence_study convergence_study.cpp)
target_link_libraries(ppcm_convergence_study PRIVATE ppcm::solvers nlohmann_json::nlohmann_json)

# Inverse solves: path tracking with Gauss-Newton, cold solves per objective.
add_executable(ppcm_inverse_benchmarks inverse_benchmarks.cpp)
target_link_libraries(ppcm_inverse_benchmarks PRIVATE ppcm::solvers benchmark::benchmark)

# Compressive loads 0..9 N at near-upright inputs: newton against ipopt.
if(PPCM_WITH_IPOPT)
  add_executable(ppcm_compression_study compression_study.cpp)
  target_link_libraries(ppcm_compression_study PRIVATE ppcm::solvers CLI11::CLI11)
endif()

# The working-modes tools: modes, path per point, a cold stable inverse.
add_executable(ppcm_modes_benchmarks modes_benchmarks.cpp)
target_link_libraries(ppcm_modes_benchmarks PRIVATE ppcm::solvers benchmark::benchmark)

# Attainable target stiffnesses: the global search against each local solve
# (ipopt, nlopt and ceres by name).
if(PPCM_WITH_CERES AND PPCM_WITH_IPOPT AND PPCM_WITH_NLOPT)
  add_executable(ppcm_stiffness_study stiffness_study.cpp)
  target_link_libraries(ppcm_stiffness_study PRIVATE ppcm::solvers CLI11::CLI11 nlohmann_json::nlohmann_json)
endif()

# Stiffness shaping: the cold global search, warm tracking, the attainable range.
add_executable(ppcm_stiffness_benchmarks stiffness_benchmarks.cpp)
target_link_libraries(ppcm_stiffness_benchmarks PRIVATE ppcm::solvers benchmark::benchmark)

# The stiffness and stability analysis against n (the O(n) chain elimination
# against the dense reference).
add_executable(ppcm_analysis_benchmarks analysis_benchmarks.cpp)
target_link_libraries(ppcm_analysis_benchmarks PRIVATE ppcm::solvers benchmark::benchmark)
# The energy descent's header is private to the newton backend.
target_include_directories(ppcm_analysis_benchmarks PRIVATE ${PROJECT_SOURCE_DIR}/solvers/newton)

# A fresh process's first solve against the same solve in steady state.
add_executable(ppcm_first_solve first_solve.cpp)
target_link_libraries(ppcm_first_solve PRIVATE ppcm::solvers)
