cmake_minimum_required(VERSION 3.18)
project(ppcm VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the solvers and benchmarks are meaningless in Debug.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(PPCM_BUILD_TESTS "Build the test suite" ON)
option(PPCM_BUILD_BENCHMARKS "Build the benchmarks" ON)

# All dependencies come from Debian's packages (see README.md).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra)

add_subdirectory(core)
add_subdirectory(problems)
add_subdirectory(solvers)
add_subdirectory(experiments)

if(PPCM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PPCM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
