# Debian's Ipopt 3.11 ships no CMake package: pkg-config (its flags include -DHAVE_CSTDDEF).
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
add_library(ppcm_solver_ipopt ipopt_backend.cpp ipopt_inverse.cpp)
target_include_directories(ppcm_solver_ipopt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ppcm_solver_ipopt PUBLIC ppcm_solver_base PRIVATE PkgConfig::IPOPT)
