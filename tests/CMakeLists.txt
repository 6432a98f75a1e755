find_package(doctest REQUIRED)
include(${doctest_DIR}/doctest.cmake)

add_library(bmm_test_main OBJECT doctest_main.cpp)
target_link_libraries(bmm_test_main PUBLIC doctest::doctest)
bmm_target_warnings(bmm_test_main)

# Each tests/test_*.cpp is its own executable; every TEST_CASE becomes a CTest test.
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  # test_cli* run the bmm executable: it needs the tool (BMM_BUILD_TOOLS) and must be built after it.
  if(name MATCHES "^test_cli" AND NOT TARGET bmm_cli)
    continue()
  endif()
  add_executable(${name} ${source})
  if(name MATCHES "^test_cli")
    add_dependencies(${name} bmm_cli)
  endif()
  target_link_libraries(${name} PRIVATE bmm::bmm bmm_test_main doctest::doctest
                        nlohmann_json::nlohmann_json)
  target_include_directories(${name} SYSTEM PRIVATE ${PCG_INCLUDE_DIR})
  target_compile_definitions(${name} PRIVATE
    BMM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    BMM_CLI_PATH="$<$<TARGET_EXISTS:bmm_cli>:$<TARGET_FILE:bmm_cli>>")
  bmm_target_warnings(${name})
  doctest_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 600)
endforeach()
