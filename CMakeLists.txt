cmake_minimum_required(VERSION 3.18)
project(ppcm VERSION 0.1.0 LANGUAGES CXX)

# Whether ppcm is the project being built, not one added by another project
# (add_subdirectory, FetchContent): PROJECT_IS_TOP_LEVEL needs CMake 3.21.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(PPCM_TOP_LEVEL ON)
else()
  set(PPCM_TOP_LEVEL OFF)
endif()

# Release by default: the solvers and benchmarks are meaningless in Debug.
# Not for a parent project: its build type is its own.
if(PPCM_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(PPCM_BUILD_TESTS "Build the test suite" ${PPCM_TOP_LEVEL})
option(PPCM_BUILD_BENCHMARKS "Build the benchmarks" ${PPCM_TOP_LEVEL})
# The optional backends (newton and newton-dense are always built).
option(PPCM_WITH_CERES "Build the Ceres backends (ceres, ceres-numeric)" ON)
option(PPCM_WITH_IPOPT "Build the Ipopt backends (ipopt; without it the inverse solve defaults to newton)" ON)
option(PPCM_WITH_NLOPT "Build the NLopt backends (nlopt, nlopt-auglag, nlopt-global)" ON)

# All dependencies come from Debian's packages (see README.md).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

include(GNUInstallDirs)
include(cmake/ppcmLibrary.cmake)

add_compile_options(-Wall -Wextra)

add_subdirectory(core)
add_subdirectory(problems)
add_subdirectory(solvers)
add_subdirectory(experiments)

# find_package(ppcm) and pkg-config ppcm for the installed libraries.
include(cmake/ppcmPackage.cmake)

if(PPCM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PPCM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# The Python module (python/, pybind11 from Debian's pybind11-dev).
option(PPCM_BUILD_PYTHON "Build the Python module ppcm" ON)
if(PPCM_BUILD_PYTHON AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()
