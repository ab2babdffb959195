# The experiments of `ppcm experiment` (README, "Experiments"): one file per
# experiment in lab/, their figure scripts in plots/ (matplotlib, Agg).
add_library(ppcm_experiments STATIC
  lab/csv_table.cpp
  lab/experiment.cpp
  lab/progress.cpp
  lab/redundancy.cpp
  lab/redundancy_sets.cpp
  lab/load_deflection.cpp
  lab/variable_stiffness.cpp
  lab/reconfiguration.cpp
  lab/workspace.cpp
  lab/convergence.cpp
  lab/solvers.cpp
)
target_include_directories(ppcm_experiments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lab)
target_link_libraries(ppcm_experiments PUBLIC ppcm::solvers nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(ppcm_experiments PRIVATE PPCM_PLOT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/plots")
# GCC 12 warns, wrongly, that the std::string in a table cell (std::variant,
# csv_table.hpp) may be used uninitialized when rows are built from braces;
# reported inside <string>, so a pragma in our files cannot silence it.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(ppcm_experiments PUBLIC -Wno-maybe-uninitialized)
endif()

# The `ppcm` tool (docs/cli.md).
add_library(ppcm_cli STATIC
  cli/arguments.cpp
  cli/batch.cpp
  cli/experiment_command.cpp
  cli/forward_output.cpp
  cli/commands.cpp
  cli/inverse_output.cpp
  cli/guess_file.cpp
  cli/modes_path_output.cpp
  cli/stiffness_range_output.cpp
)
target_include_directories(ppcm_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(ppcm_cli PUBLIC ppcm::solvers ppcm_experiments CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(ppcm cli/main.cpp)
target_link_libraries(ppcm PRIVATE ppcm_cli)
target_compile_definitions(ppcm PRIVATE PPCM_VERSION="${PROJECT_VERSION}")

# The tool, installed beside the libraries.
install(TARGETS ppcm)
