# The API reference: `cmake --build --preset release --target docs` runs Doxygen (Debian: doxygen)
# over every layer's public headers into <build>/api-docs/html; any Doxygen warning fails the target
# (docs/Doxyfile.in). Defined only when Doxygen is found.
find_package(Doxygen QUIET)
if(NOT DOXYGEN_FOUND)
  return()
endif()
set(BMM_DOCS_INPUT "")
foreach(dir kernels models io engine tools/experiments)  # whichever layers exist
  # The glob re-runs CMake when a layer's headers appear or go.
  file(GLOB_RECURSE bmm_docs_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${dir}/include/*.hpp)
  if(bmm_docs_headers)
    string(APPEND BMM_DOCS_INPUT " \"${PROJECT_SOURCE_DIR}/${dir}/include\"")
  endif()
endforeach()
set(BMM_DOCS_OUTPUT ${PROJECT_BINARY_DIR}/api-docs)
configure_file(${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${PROJECT_BINARY_DIR}/Doxyfile @ONLY)
add_custom_target(docs
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${BMM_DOCS_OUTPUT}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${BMM_DOCS_OUTPUT}
  COMMAND Doxygen::doxygen ${PROJECT_BINARY_DIR}/Doxyfile
  COMMAND ${CMAKE_COMMAND} -E echo "API reference: ${BMM_DOCS_OUTPUT}/html/index.html"
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  SOURCES ${PROJECT_SOURCE_DIR}/docs/Doxyfile.in ${PROJECT_SOURCE_DIR}/docs/doxygen_filter.awk
  COMMENT "Doxygen: API reference of the public headers"
  VERBATIM)
