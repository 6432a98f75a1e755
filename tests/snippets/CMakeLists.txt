# The C++ snippets of README.md, bench/README.md and docs/**/*.md, compiled against the library and, where
# they are programs, run: the docs cannot rot. tools/extract_snippets.py extracts them (its header says
# how a snippet is marked) at configure time; editing a Markdown file re-runs the extraction. Per
# snippet n of FILE.md: "docs:FILE.md snippet n compiles", then "... runs" (exit 0) for a program, and
# "... is PATH" for a block that shows a whole repository file.
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(WARNING "python3 not found: the docs' C++ snippets are not tested")
  return()
endif()
file(GLOB_RECURSE snippet_docs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
list(PREPEND snippet_docs ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/bench/README.md)
set(extractor ${PROJECT_SOURCE_DIR}/tools/extract_snippets.py)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${snippet_docs} ${extractor})
set(out ${CMAKE_CURRENT_BINARY_DIR}/src)
execute_process(COMMAND ${Python3_EXECUTABLE} ${extractor} --root ${PROJECT_SOURCE_DIR} --out ${out} ${snippet_docs}
                RESULT_VARIABLE extracted)
if(NOT extracted EQUAL 0)
  message(FATAL_ERROR "tools/extract_snippets.py failed (${extracted})")
endif()
include(${out}/snippets.cmake)

add_custom_target(bmm_doc_snippets)  # builds them all (not part of `all`: the tests build each)
foreach(entry IN LISTS BMM_SNIPPETS)
  string(REGEX MATCH "^([^|]*)\\|([^|]*)\\|([^|]*):([0-9]+)\\|([^|]*)\\|(.*)$" matched "${entry}")
  set(name ${CMAKE_MATCH_1})
  set(kind ${CMAKE_MATCH_2})
  set(doc ${CMAKE_MATCH_3})
  set(file ${CMAKE_MATCH_5})
  separate_arguments(args UNIX_COMMAND "${CMAKE_MATCH_6}")
  string(REGEX MATCH "[0-9]+$" number "${name}")
  set(test "docs:${doc} snippet ${number}")
  set(target snippet_${name})
  if(kind STREQUAL "fragment")
    add_library(${target} OBJECT EXCLUDE_FROM_ALL ${out}/${name}.cpp)
  else()
    add_executable(${target} EXCLUDE_FROM_ALL ${out}/${name}.cpp)
  endif()
  target_link_libraries(${target} PRIVATE bmm::bmm)
  # A tour names its results without using them all: unused variables are not a fault of a snippet.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-variable -Wno-unused-but-set-variable)
  add_dependencies(bmm_doc_snippets ${target})
  # One build at a time in the build tree (RESOURCE_LOCK), even under ctest -j.
  add_test(NAME "${test} compiles" COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target ${target})
  set_tests_properties("${test} compiles" PROPERTIES RESOURCE_LOCK bmm_build_tree FIXTURES_SETUP ${target})
  if(NOT kind STREQUAL "fragment")
    add_test(NAME "${test} runs" COMMAND ${target} ${args} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties("${test} runs" PROPERTIES FIXTURES_REQUIRED ${target} TIMEOUT 600)
  endif()
  if(kind STREQUAL "file")
    add_test(NAME "${test} is ${file}"
             COMMAND ${CMAKE_COMMAND} -E compare_files ${out}/${name}.cpp ${PROJECT_SOURCE_DIR}/${file})
  endif()
endforeach()
