# Debian's Ipopt 3.11 ships no CMake package: pkg-config (its flags include
# -DHAVE_CSTDDEF). cmake/ppcmConfig.cmake.in re-creates PkgConfig::IPOPT.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
ppcm_add_library(ppcm_solver_ipopt solver_ipopt include ipopt_backend.cpp ipopt_inverse.cpp)
target_link_libraries(ppcm_solver_ipopt PUBLIC ppcm_solver_base PRIVATE PkgConfig::IPOPT)
