# The Python package `bmm` (pybind11; Debian pybind11-dev, python3-numpy, python3-pytest). Built when
# pybind11 and a Python 3 interpreter with its headers are found: after `cmake --build`, the package is
# <build dir>/python/bmm (PYTHONPATH=<build dir>/python python3 -c "import bmm"); `cmake --install`
# puts it into Debian's dist-packages (BMM_PYTHON_INSTALL_DIR). Its pytest suite is a CTest test.
# Debian's python3 (its numpy and pytest are the Debian packages), unless the caller names another;
# pybind11 then uses the same interpreter and headers (its FindPython mode).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG QUIET)
if(NOT (Python_FOUND AND pybind11_FOUND))
  message(STATUS "bmm: Python package not built (needs pybind11-dev and python3-dev: tools/install-deps.sh)")
  return()
endif()
if(NOT TARGET bmm_fuse)
  message(STATUS "bmm: Python package not built (bmm.fuse needs the command's run loop: BMM_BUILD_TOOLS=ON)")
  return()
endif()

set(package_dir ${CMAKE_BINARY_DIR}/python/bmm)
file(GLOB python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(bmm_python NO_EXTRAS ${python_sources})  # NO_EXTRAS: no LTO (GCC 12 false warnings at its link)
set_target_properties(bmm_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${package_dir})
target_link_libraries(bmm_python PRIVATE bmm_fuse bmm::bmm TBB::tbb)
target_compile_definitions(bmm_python PRIVATE BMM_PYTHON_VERSION="${PROJECT_VERSION}")
bmm_target_warnings(bmm_python)

# The pure-Python part of the package, copied next to the extension.
file(GLOB package_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bmm/*.py)
foreach(f ${package_files})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${package_dir}/${name} COPYONLY)
endforeach()

# Where Debian's python3 looks: /usr/lib/python3/dist-packages for the prefix /usr, and
# <prefix>/lib/python3.X/dist-packages otherwise (/usr/local/lib/python3.11/dist-packages is on its path).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(default_python_dir "lib/python3/dist-packages")
else()
  set(default_python_dir "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages")
endif()
set(BMM_PYTHON_INSTALL_DIR "${default_python_dir}" CACHE STRING
    "Where cmake --install puts the Python package bmm, relative to the prefix")
install(TARGETS bmm_python LIBRARY DESTINATION ${BMM_PYTHON_INSTALL_DIR}/bmm)
install(FILES ${package_files} DESTINATION ${BMM_PYTHON_INSTALL_DIR}/bmm)

if(BMM_BUILD_TESTS)
  add_test(NAME python:pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  # BMM_CLI: the command, for the tests that compare bmm.fuse with it.
  set_tests_properties(python:pytest PROPERTIES ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;BMM_CLI=$<TARGET_FILE:bmm_cli>"
                       TIMEOUT 600)
endif()
