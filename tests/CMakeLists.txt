find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per layer keeps link times short on two cores. A backend's
# own tests are built only with it (PPCM_WITH_CERES, ...); the others skip,
# saying so, what needs a backend that was not built.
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
  test_inverse.cpp
  test_time_limits.cpp
)
target_link_libraries(ppcm_forward_tests PRIVATE ppcm::solvers GTest::gtest_main)
# test_newton.cpp tests the structured step's block elimination, a header
# private to the newton backend.
target_include_directories(ppcm_forward_tests PRIVATE ${PROJECT_SOURCE_DIR}/solvers/newton)
gtest_discover_tests(ppcm_forward_tests DISCOVERY_TIMEOUT 60)

# The tool, run as a user runs it: exit codes and messages.
# ppcm::solvers only for its registry: which backends the tool has.
add_executable(ppcm_cli_tests test_cli.cpp)
target_link_libraries(ppcm_cli_tests PRIVATE ppcm::solvers GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(ppcm_cli_tests PRIVATE PPCM_BINARY="$<TARGET_FILE:ppcm>")
add_dependencies(ppcm_cli_tests ppcm)
gtest_discover_tests(ppcm_cli_tests DISCOVERY_TIMEOUT 60)

# The derivatives problems/ hands to the backends, against finite differences.
add_executable(ppcm_problem_tests test_problem_jacobians.cpp test_chain_hessian.cpp test_reduced_energy_hessian.cpp)
target_link_libraries(ppcm_problem_tests PRIVATE ppcm::problems GTest::gtest_main)
gtest_discover_tests(ppcm_problem_tests DISCOVERY_TIMEOUT 60)

# The redundancy at a held pose: the wrench chart's shooting against the
# forward solve and central differences, the sampling of every working mode
# and the global stiffness search built on it.
add_executable(ppcm_redundancy_tests test_wrench_chart.cpp test_stiffness_search.cpp)
target_link_libraries(ppcm_redundancy_tests PRIVATE ppcm::solvers GTest::gtest_main)
gtest_discover_tests(ppcm_redundancy_tests DISCOVERY_TIMEOUT 60)

if(PPCM_WITH_NLOPT)
  # The NLopt backends (energy form) against newton-dense.
  add_executable(ppcm_nlopt_tests test_nlopt_backend.cpp)
  target_link_libraries(ppcm_nlopt_tests PRIVATE ppcm::solvers GTest::gtest_main)
  gtest_discover_tests(ppcm_nlopt_tests DISCOVERY_TIMEOUT 60)
endif()

if(PPCM_WITH_IPOPT)
  # The Ipopt backend against newton-dense. Its MUMPS is not thread-safe: the
  # tests solve one after another on one thread (separate processes are fine).
  add_executable(ppcm_ipopt_tests test_ipopt_backend.cpp)
  target_link_libraries(ppcm_ipopt_tests PRIVATE ppcm::solvers GTest::gtest_main)
  gtest_discover_tests(ppcm_ipopt_tests DISCOVERY_TIMEOUT 60)
endif()

# CI's benchmark floors (issue: a slower or less robust solver is noticed).
# Alone on the machine, so that the ratios are not skewed by other tests.
# Always registered: without the benchmarks it fails and says why, rather
# than vanishing from the suite.
if(PPCM_BUILD_BENCHMARKS)
  add_test(NAME benchmark_floors
           COMMAND bash ${PROJECT_SOURCE_DIR}/benchmarks/ci_check.sh $<TARGET_FILE_DIR:ppcm_forward_benchmarks>)
else()
  add_test(NAME benchmark_floors
           COMMAND sh -c "echo 'the benchmarks are not built (PPCM_BUILD_BENCHMARKS=OFF): no floor was checked'; exit 1")
endif()
set_tests_properties(benchmark_floors PROPERTIES RUN_SERIAL TRUE TIMEOUT 1800)

# The inverse problem's objectives and the compliance sensitivity they use,
# against the equilibrium analysis and central differences.
add_executable(ppcm_inverse_objective_tests test_inverse_objectives.cpp)
target_link_libraries(ppcm_inverse_objective_tests PRIVATE ppcm::solvers GTest::gtest_main)
gtest_discover_tests(ppcm_inverse_objective_tests DISCOVERY_TIMEOUT 60)

if(PPCM_WITH_CERES)
  # The Ceres backends (analytic and numeric Jacobian) against newton-dense.
  add_executable(ppcm_ceres_tests test_ceres_backend.cpp)
  target_link_libraries(ppcm_ceres_tests PRIVATE ppcm::solvers GTest::gtest_main)
  gtest_discover_tests(ppcm_ceres_tests DISCOVERY_TIMEOUT 60)
endif()

if(PPCM_WITH_NLOPT)
  # The NLopt inverse backends (SLSQP, multistart) against the Gauss-Newton
  # `newton` inverse backend and the forward round trip.
  add_executable(ppcm_nlopt_inverse_tests test_nlopt_inverse.cpp)
  target_link_libraries(ppcm_nlopt_inverse_tests PRIVATE ppcm::solvers GTest::gtest_main)
  gtest_discover_tests(ppcm_nlopt_inverse_tests DISCOVERY_TIMEOUT 60)
endif()

# Every inverse backend of the registry on every objective it supports.
# Ipopt among them: one thread, solves one after another.
add_executable(ppcm_inverse_backend_tests test_inverse_backends.cpp)
target_link_libraries(ppcm_inverse_backend_tests PRIVATE ppcm::solvers GTest::gtest_main)
gtest_discover_tests(ppcm_inverse_backend_tests DISCOVERY_TIMEOUT 60)

if(PPCM_WITH_CERES)
  # The Ceres inverse backend (penalty form), through the registry, against
  # the `newton` inverse backend and round trips.
  add_executable(ppcm_ceres_inverse_tests test_ceres_inverse.cpp)
  target_link_libraries(ppcm_ceres_inverse_tests PRIVATE ppcm::solvers GTest::gtest_main)
  gtest_discover_tests(ppcm_ceres_inverse_tests DISCOVERY_TIMEOUT 60)
endif()

if(PPCM_WITH_IPOPT)
  # The Ipopt inverse backend, through the registry, against the `newton`
  # inverse backend, the equilibrium analysis and forward round trips. MUMPS is
  # not thread-safe: the solves run one after another on the test's thread.
  add_executable(ppcm_ipopt_inverse_tests test_ipopt_inverse.cpp)
  target_link_libraries(ppcm_ipopt_inverse_tests PRIVATE ppcm::solvers GTest::gtest_main)
  gtest_discover_tests(ppcm_ipopt_inverse_tests DISCOVERY_TIMEOUT 60)
endif()

# Every equilibrium at given inputs (seeded starts and deflation), and the
# mirror symmetry of what is found.
add_executable(ppcm_modes_tests test_modes.cpp)
target_link_libraries(ppcm_modes_tests PRIVATE ppcm::solvers GTest::gtest_main)
gtest_discover_tests(ppcm_modes_tests DISCOVERY_TIMEOUT 60)

# Pseudo-arclength continuation along an input or load path: folds, branch
# points and snaps against fine sweeps.
add_executable(ppcm_path_tests test_path.cpp)
target_link_libraries(ppcm_path_tests PRIVATE ppcm::solvers GTest::gtest_main)
target_include_directories(ppcm_path_tests PRIVATE ${PROJECT_SOURCE_DIR}/solvers/drive/src)
gtest_discover_tests(ppcm_path_tests DISCOVERY_TIMEOUT 60)

# No heap allocation inside a Newton iteration, nor growing with n in a
# repeated solve or analysis (a counting malloc; skipped under sanitizers).
add_executable(ppcm_allocation_tests test_allocations.cpp)
target_link_libraries(ppcm_allocation_tests PRIVATE ppcm::solvers GTest::gtest_main)
gtest_discover_tests(ppcm_allocation_tests DISCOVERY_TIMEOUT 60)

# Issue 13, reliability. Fuzzing (seeded, the case counts in the log of
# `ctest -V` or `--output-on-failure`): model files through the parser
# in-process, and the tool as a process with mutated command lines, model
# and --guess files.
add_executable(ppcm_fuzz_tests test_fuzz.cpp)
target_link_libraries(ppcm_fuzz_tests PRIVATE ppcm::core GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(ppcm_fuzz_tests PRIVATE PPCM_BINARY="$<TARGET_FILE:ppcm>")
add_dependencies(ppcm_fuzz_tests ppcm)
gtest_discover_tests(ppcm_fuzz_tests DISCOVERY_TIMEOUT 60)

# Stability against the energy's finite-difference Hessian on the closure
# manifold and the sway buckling load; README claims that had no test that
# could fail (eq. 10 with other radii, the axial stiffness by differences,
# Newton without K_J).
add_executable(ppcm_reliability_tests test_stability.cpp test_readme_claims.cpp test_analysis_structured.cpp)
target_link_libraries(ppcm_reliability_tests PRIVATE ppcm::solvers GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(ppcm_reliability_tests PRIVATE PPCM_BINARY="$<TARGET_FILE:ppcm>")
add_dependencies(ppcm_reliability_tests ppcm)
gtest_discover_tests(ppcm_reliability_tests DISCOVERY_TIMEOUT 60)

# libFuzzer on the model parser: only with clang (-fsanitize=fuzzer is
# clang's). The parser's sources are compiled into the target itself so that
# libFuzzer's coverage instrumentation sees them. Usage: fuzz_model_parser.cpp.
# ctest runs 20000 inputs from the default model with a fixed seed.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(ppcm_model_fuzzer fuzz_model_parser.cpp
                 ${PROJECT_SOURCE_DIR}/core/src/model_json.cpp ${PROJECT_SOURCE_DIR}/core/src/default_model.cpp)
  target_include_directories(ppcm_model_fuzzer PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
  target_link_libraries(ppcm_model_fuzzer PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
  target_compile_options(ppcm_model_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(ppcm_model_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  add_test(NAME ppcm_model_fuzzer_short
           COMMAND sh -c "d=$(mktemp -d) && $<TARGET_FILE:ppcm> model > $d/default.json && $<TARGET_FILE:ppcm_model_fuzzer> -seed=1 -runs=20000 $d; s=$?; rm -rf $d; exit $s")
endif()

# The installed package as a user sees it (tests/install_test.sh): this build
# installed into a temporary prefix, examples/downstream built against it by
# find_package(ppcm) and by pkg-config, run, its pose checked.
add_test(NAME install_and_build_example
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR}/examples/downstream ${CMAKE_COMMAND} ${CMAKE_CXX_COMPILER} $<CONFIG>)
set_tests_properties(install_and_build_example PROPERTIES TIMEOUT 600)

# `ppcm batch` run as a user runs it: its answers against the single
# commands' (cold and warm-started), merged shards, a bad line among good
# ones, --csv, --jobs, and the refusal of bad batch options.
add_executable(ppcm_batch_tests test_batch.cpp)
target_link_libraries(ppcm_batch_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(ppcm_batch_tests PRIVATE PPCM_BINARY="$<TARGET_FILE:ppcm>")
add_dependencies(ppcm_batch_tests ppcm)
gtest_discover_tests(ppcm_batch_tests DISCOVERY_TIMEOUT 60)

# The documentation against the tool (docs/): the model schema against what
# the parser accepts and what `ppcm model` writes, and docs/cli.md against
# every subcommand's --help (tests/check_model_schema.py, check_cli_doc.py).
# The schema check needs python3-jsonschema (scripts/install-deps.sh); without
# it the test fails and says so.
find_program(PPCM_DOCS_PYTHON3 NAMES python3 HINTS /usr/bin)
if(PPCM_DOCS_PYTHON3)
  add_test(NAME docs_model_schema
           COMMAND ${PPCM_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_model_schema.py $<TARGET_FILE:ppcm>
                   ${PROJECT_SOURCE_DIR}/docs/model.schema.json)
  add_test(NAME docs_cli_reference
           COMMAND ${PPCM_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_cli_doc.py $<TARGET_FILE:ppcm>
                   ${PROJECT_SOURCE_DIR}/docs/cli.md)
else()
  add_test(NAME docs_model_schema COMMAND sh -c "echo 'python3 not found: the model schema was not checked'; exit 1")
  add_test(NAME docs_cli_reference COMMAND sh -c "echo 'python3 not found: docs/cli.md was not checked'; exit 1")
endif()
set_tests_properties(docs_model_schema docs_cli_reference PROPERTIES TIMEOUT 300)

# The experiments (experiments/lab) in their small configurations (n = 10,
# coarse grids): the physics claims each one checks, and the files it writes.
add_executable(ppcm_experiment_tests
  test_experiment_framework.cpp
  test_experiment_redundancy.cpp
  test_experiment_load_deflection.cpp
  test_experiment_variable_stiffness.cpp
  test_experiment_reconfiguration.cpp
  test_experiment_workspace.cpp
  test_experiment_convergence.cpp
  test_experiment_solvers.cpp
)
target_link_libraries(ppcm_experiment_tests PRIVATE ppcm_experiments GTest::gtest_main)
gtest_discover_tests(ppcm_experiment_tests DISCOVERY_TIMEOUT 60)
# The same through the tool, figures included: exit 0, every figure and
# table written, every CSV column documented in the README with its unit.
if(PPCM_DOCS_PYTHON3)
  add_test(NAME experiments_quick_all
           COMMAND ${PPCM_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_experiments.py $<TARGET_FILE:ppcm>
                   ${PROJECT_SOURCE_DIR}/README.md ${CMAKE_CURRENT_BINARY_DIR}/experiments_quick_all)
  set_tests_properties(experiments_quick_all PROPERTIES TIMEOUT 1500)
endif()
