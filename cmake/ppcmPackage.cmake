# The installed package: the export set ppcmTargets (ppcm_add_library) as
# ppcm::*, with ppcmConfig.cmake for find_package and ppcm.pc for pkg-config.
include(CMakePackageConfigHelpers)

set(PPCM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ppcm)
install(EXPORT ppcmTargets NAMESPACE ppcm:: DESTINATION ${PPCM_CMAKE_DIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/ppcmConfig.cmake.in ${PROJECT_BINARY_DIR}/ppcmConfig.cmake
                              INSTALL_DESTINATION ${PPCM_CMAKE_DIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/ppcmConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/ppcmConfig.cmake ${PROJECT_BINARY_DIR}/ppcmConfigVersion.cmake
        DESTINATION ${PPCM_CMAKE_DIR})

# ppcm.pc. Static libraries (the default) need the backends' own libraries
# on every link line; shared ones only in a static link (*.private).
get_property(_ppcm_libs GLOBAL PROPERTY PPCM_LIBRARIES)
list(REVERSE _ppcm_libs)  # users before what they use
list(TRANSFORM _ppcm_libs PREPEND -l)
set(PPCM_PC_REQUIRES eigen3 nlohmann_json)
set(PPCM_PC_LIBS ${_ppcm_libs})
set(PPCM_PC_REQUIRES_PRIVATE)
set(PPCM_PC_LIBS_PRIVATE)
if(BUILD_SHARED_LIBS)
  set(_ppcm_deps _PRIVATE)
endif()
if(PPCM_WITH_CERES)
  # No ceres.pc in Debian; its shared libceres.so, and glog, which its
  # headers' inline code calls.
  list(APPEND PPCM_PC_LIBS${_ppcm_deps} -lceres)
  list(APPEND PPCM_PC_REQUIRES${_ppcm_deps} libglog)
endif()
if(PPCM_WITH_IPOPT)
  list(APPEND PPCM_PC_REQUIRES${_ppcm_deps} ipopt)
endif()
if(PPCM_WITH_NLOPT)
  list(APPEND PPCM_PC_REQUIRES${_ppcm_deps} nlopt)
endif()
foreach(field REQUIRES LIBS REQUIRES_PRIVATE LIBS_PRIVATE)
  list(JOIN PPCM_PC_${field} " " PPCM_PC_${field})
endforeach()
# Relocatable (cmake --install --prefix elsewhere): paths from the .pc's own
# directory, unless a directory was given absolute.
set(PPCM_PC_DIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
if(IS_ABSOLUTE ${PPCM_PC_DIR})
  set(PPCM_PC_PREFIX ${CMAKE_INSTALL_PREFIX})
else()
  file(RELATIVE_PATH _ppcm_up /${PPCM_PC_DIR} /)  # ../.. (with a trailing /)
  string(REGEX REPLACE "/$" "" _ppcm_up ${_ppcm_up})
  set(PPCM_PC_PREFIX "\${pcfiledir}/${_ppcm_up}")
endif()
foreach(dir LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE ${CMAKE_INSTALL_${dir}})
    set(PPCM_PC_${dir} ${CMAKE_INSTALL_${dir}})
  else()
    set(PPCM_PC_${dir} "\${prefix}/${CMAKE_INSTALL_${dir}}")
  endif()
endforeach()
configure_file(${CMAKE_CURRENT_LIST_DIR}/ppcm.pc.in ${PROJECT_BINARY_DIR}/ppcm.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/ppcm.pc DESTINATION ${PPCM_PC_DIR})
