find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per layer keeps link times short on two cores.
add_executable(ppcm_core_tests
  test_se2.cpp
  test_model_json.cpp
  test_limb_kinematics.cpp
)
target_link_libraries(ppcm_core_tests PRIVATE ppcm::core GTest::gtest_main)
gtest_discover_tests(ppcm_core_tests DISCOVERY_TIMEOUT 60)

# The forward solve: physics against published and analytic values.
add_executable(ppcm_forward_tests
  test_cantilever.cpp
  test_forward_physics.cpp
  test_newton.cpp
  test_backends.cpp
)
target_link_libraries(ppcm_forward_tests PRIVATE ppcm::solvers ppcm_solver_newton GTest::gtest_main)
gtest_discover_tests(ppcm_forward_tests DISCOVERY_TIMEOUT 60)

# The tool, run as a user runs it: exit codes and messages.
add_executable(ppcm_cli_tests test_cli.cpp)
target_link_libraries(ppcm_cli_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(ppcm_cli_tests PRIVATE PPCM_BINARY="$<TARGET_FILE:ppcm>")
add_dependencies(ppcm_cli_tests ppcm)
gtest_discover_tests(ppcm_cli_tests DISCOVERY_TIMEOUT 60)

# The derivatives problems/ hands to the backends, against finite differences.
add_executable(ppcm_problem_tests test_problem_jacobians.cpp)
target_link_libraries(ppcm_problem_tests PRIVATE ppcm::problems GTest::gtest_main)
gtest_discover_tests(ppcm_problem_tests DISCOVERY_TIMEOUT 60)

# The NLopt backends (energy form) against newton-dense.
add_executable(ppcm_nlopt_tests test_nlopt_backend.cpp)
target_link_libraries(ppcm_nlopt_tests PRIVATE ppcm::solvers GTest::gtest_main)
gtest_discover_tests(ppcm_nlopt_tests DISCOVERY_TIMEOUT 60)
