# What the test programs share: the headers of this folder (reference data and seeded generators,
# temporary directories, error_of, BMM_SKIP, running the bmm tool) and the skip state.
add_library(bmm_test_support STATIC skip.cpp)
target_include_directories(bmm_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(bmm_test_support SYSTEM PUBLIC ${PCG_INCLUDE_DIR})
# bmm_internal: the shared private headers, for the tests of the private SIMD helpers.
target_link_libraries(bmm_test_support PUBLIC bmm::bmm bmm::experiments bmm_internal doctest::doctest
                      nlohmann_json::nlohmann_json)
target_compile_definitions(bmm_test_support PUBLIC
  BMM_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
  BMM_CLI_PATH="$<$<TARGET_EXISTS:bmm_cli>:$<TARGET_FILE:bmm_cli>>")
# Cross-built (the aarch64 toolchain): the CLI tests run bmm through the same emulator as CTest.
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  list(GET CMAKE_CROSSCOMPILING_EMULATOR 0 emulator)
  target_compile_definitions(bmm_test_support PUBLIC BMM_CLI_EMULATOR="${emulator}")
endif()
bmm_target_warnings(bmm_test_support)
