# The Python module `ppcm` (pybind11 from Debian's pybind11-dev) over the
# tool's library ppcm_cli. Built for Debian's /usr/bin/python3 by default:
# the first python3 on PATH may lack numpy and pytest.
if(NOT DEFINED Python_EXECUTABLE)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python the module ppcm is built and tested for")
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

# Target ppcm_python, file ppcm.<abi>.so: the target name ppcm is the tool's.
# Its own folder, so that PYTHONPATH holds nothing else.
pybind11_add_module(ppcm_python module.cpp json_python.cpp)
set_target_properties(ppcm_python PROPERTIES OUTPUT_NAME ppcm LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/module)
target_link_libraries(ppcm_python PRIVATE ppcm_cli)
target_compile_definitions(ppcm_python PRIVATE PPCM_VERSION="${PROJECT_VERSION}")

if(PPCM_BUILD_TESTS)
  # PYTHONPATH: the module; PPCM_BINARY: the tool the answers are compared with.
  set(python_test_env PYTHONPATH=$<TARGET_FILE_DIR:ppcm_python> PPCM_BINARY=$<TARGET_FILE:ppcm>)
  foreach(test_name test_forward_cli test_errors test_shapes test_inverse_roundtrip)
    add_test(NAME python_${test_name}
             COMMAND ${CMAKE_COMMAND} -E env ${python_test_env}
                     ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests/${test_name}.py)
  endforeach()
  # The example runs as a user runs it, into the build tree.
  add_test(NAME python_example_sweep_stiffness
           COMMAND ${CMAKE_COMMAND} -E env ${python_test_env} MPLBACKEND=Agg
                   ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/examples/sweep_stiffness.py
                   ${CMAKE_CURRENT_BINARY_DIR}/sweep_stiffness.png)
endif()
