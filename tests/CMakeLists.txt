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

# The asan preset compiles the test programs at -O1 (the library keeps its build type's -O2): the
# sanitizers' instrumentation makes optimizing the large test files the slowest part of that build.
set(BMM_TEST_COMPILE_OPTIONS "" CACHE STRING "Extra compile options of the test programs (not of the library)")

# Each tests/test_*.cpp is its own executable; every TEST_CASE becomes a CTest test.
function(bmm_add_test_program name source)
  add_executable(${name} ${source})
  if(name MATCHES "^test_cli")
    add_dependencies(${name} bmm_cli)
  endif()
  target_link_libraries(${name} PRIVATE bmm_test_main bmm_test_support bmm_counting_allocator)
  if(name IN_LIST png_pixel_tests)
    target_link_libraries(${name} PRIVATE PkgConfig::CAIRO)
  endif()
  bmm_target_warnings(${name})
  target_compile_options(${name} PRIVATE ${BMM_TEST_COMPILE_OPTIONS})
  # A test case that cannot run here (BMM_SKIP) exits with 77: CTest reports it as skipped, not passed.
  doctest_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endfunction()

file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  # test_cli* run the bmm executable: it needs the tool (BMM_BUILD_TOOLS) and must be built after it.
  if(name MATCHES "^test_cli" AND NOT TARGET bmm_cli)
    continue()
  endif()
  bmm_add_test_program(${name} ${source})
endforeach()

# The private SIMD helpers (kernels/internal/simd_random.hpp: generators, compress) once more per x86
# target above the baseline, compiled with that target's flags (test_simd_random_<target>), where
# the CPU that builds them can run them: the dispatch reaches these paths only through the samplers.
if(bmm_simd_baseline STREQUAL "sse2" AND NOT CMAKE_CROSSCOMPILING)
  include(CheckCXXSourceRuns)
  set(bmm_cpu_features_sse4 "sse4.2")
  set(bmm_cpu_features_avx2 "avx2;fma;bmi2")
  set(bmm_cpu_features_avx512 "avx512f;avx512dq;avx512bw;avx512vl")
  foreach(t sse4 avx2 avx512)
    if(NOT t IN_LIST bmm_simd_targets)
      continue()
    endif()
    set(condition "1")
    foreach(feature ${bmm_cpu_features_${t}})
      string(APPEND condition " && __builtin_cpu_supports(\"${feature}\")")
    endforeach()
    check_cxx_source_runs("int main() { __builtin_cpu_init(); return (${condition}) ? 0 : 1; }" bmm_cpu_runs_${t})
    if(bmm_cpu_runs_${t})
      bmm_add_test_program(test_simd_random_${t} ${CMAKE_CURRENT_SOURCE_DIR}/test_simd_random.cpp)
      target_compile_options(test_simd_random_${t} PRIVATE ${bmm_simd_flags_${t}})
      bmm_target_warnings(test_simd_random_${t} INTRINSICS)  # GCC 12's AVX-512 intrinsics (cmake/Warnings.cmake)
    endif()
  endforeach()
endif()
add_subdirectory(snippets)  # the docs' C++ snippets, compiled and run

# The per-target objects of the SIMD dispatch hold only their target's symbols and instructions.
if(bmm_simd_baseline STREQUAL "sse2")
  add_test(NAME simd_objects COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_BINARY_DIR} -DNM=${CMAKE_NM}
           -DOBJDUMP=${CMAKE_OBJDUMP} "-DTARGETS=${bmm_simd_targets}" -P ${CMAKE_CURRENT_SOURCE_DIR}/simd_objects_check.cmake)
endif()
# Raw SIMD intrinsics only in kernels/, where the dispatch lives.
add_test(NAME intrinsics_only_in_kernels COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR}
         -P ${CMAKE_CURRENT_SOURCE_DIR}/intrinsics_check.cmake)
