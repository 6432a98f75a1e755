# Compiler warnings of the project's own targets (never of the dependencies: their headers are
# included with -isystem). bmm_target_warnings(<target> [PEDANTIC] [INTRINSICS]) adds -Wall -Wextra
# (PEDANTIC: and -Wpedantic), and -Werror when BMM_WARNINGS_AS_ERRORS is ON (tools/run-tests.sh and
# the clang-release preset turn it on). INTRINSICS: the target is compiled with -march=native, where
# Eigen's packet code inlines GCC 12's AVX-512 intrinsics; those start from `__m512d __Y = __Y;`
# (_mm512_undefined_pd() and the like), which GCC 12 reports as (maybe) uninitialized at every use.
option(BMM_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (CI)" OFF)

function(bmm_target_warnings target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "PEDANTIC;INTRINSICS" "" "")
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(arg_PEDANTIC)
    target_compile_options(${target} PRIVATE -Wpedantic)
  endif()
  if(arg_INTRINSICS AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized)
  endif()
  if(BMM_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
