# ppcm_add_library(<target> <export-name> <include-dir> <source>...)
# One library of ppcm: ppcm::<export-name> in the build tree and in the
# installed package alike, its include dir installed with the layout it has
# (include/ppcm/...), the target itself in the export set ppcmTargets.
function(ppcm_add_library target export_name include_dir)
  add_library(${target} ${ARGN})
  add_library(ppcm::${export_name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name})
  get_filename_component(include_dir ${include_dir} ABSOLUTE BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${include_dir}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  install(TARGETS ${target} EXPORT ppcmTargets)
  install(DIRECTORY ${include_dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  # In definition order (dependencies first): ppcm.pc's -l flags reverse it.
  set_property(GLOBAL APPEND PROPERTY PPCM_LIBRARIES ${target})
endfunction()
