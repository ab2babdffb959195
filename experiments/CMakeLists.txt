# The `ppcm` tool (docs/cli.md).
add_library(ppcm_cli STATIC
  cli/arguments.cpp
  cli/batch.cpp
  cli/forward_output.cpp
  cli/commands.cpp
  cli/inverse_output.cpp
  cli/guess_file.cpp
  cli/modes_path_output.cpp
  cli/stiffness_range_output.cpp
)
target_include_directories(ppcm_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(ppcm_cli PUBLIC ppcm::solvers CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(ppcm cli/main.cpp)
target_link_libraries(ppcm PRIVATE ppcm_cli)
target_compile_definitions(ppcm PRIVATE PPCM_VERSION="${PROJECT_VERSION}")

# The tool, installed beside the libraries.
install(TARGETS ppcm)
