find_package(doctest REQUIRED)
include(${doctest_DIR}/doctest.cmake)

add_subdirectory(support)
if(NOT TARGET bmm_counting_allocator)
  add_subdirectory(counting_allocator)
endif()

add_library(bmm_test_main OBJECT doctest_main.cpp)
target_link_libraries(bmm_test_main PUBLIC bmm_test_support)
bmm_target_warnings(bmm_test_main)

# The CLI tests that check what the PNG figures show decode them with cairo (support/png_pixels.hpp).
set(png_pixel_tests test_cli_egi test_cli_fuse_baselines)
if(TARGET bmm_cli)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
endif()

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
  target_link_libraries(${name} PRIVATE bmm_test_main bmm_test_support bmm_counting_allocator)
  if(name IN_LIST png_pixel_tests)
    target_link_libraries(${name} PRIVATE PkgConfig::CAIRO)
  endif()
  bmm_target_warnings(${name})
  # A test case that cannot run here (BMM_SKIP) exits with 77: CTest reports it as skipped, not passed.
  doctest_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endforeach()
add_subdirectory(snippets)  # the docs' C++ snippets, compiled and run

# The per-target objects of the SIMD dispatch hold only their target's symbols and instructions.
if(bmm_simd_baseline STREQUAL "sse2")
  add_test(NAME simd_objects COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_BINARY_DIR} -DNM=${CMAKE_NM}
           -DOBJDUMP=${CMAKE_OBJDUMP} "-DTARGETS=${bmm_simd_targets}" -P ${CMAKE_CURRENT_SOURCE_DIR}/simd_objects_check.cmake)
endif()
