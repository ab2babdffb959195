# A project using an installed ppcm: configure it with
#   cmake -S examples/downstream -B build-example -DCMAKE_PREFIX_PATH=<ppcm's prefix>
cmake_minimum_required(VERSION 3.18)
project(ppcm_downstream LANGUAGES CXX)

find_package(ppcm REQUIRED)

add_executable(ppcm_downstream main.cpp)
target_compile_features(ppcm_downstream PRIVATE cxx_std_17)
target_link_libraries(ppcm_downstream PRIVATE ppcm::solvers)
