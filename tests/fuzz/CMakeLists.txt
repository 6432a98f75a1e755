# libFuzzer targets (clang only; configure with the `fuzz` preset, run with tools/fuzz.sh). Each
# tests/fuzz/fuzz_<name>.cpp is one program fuzz_<name> whose seed corpus is tests/fuzz/corpus/<name>/.
# The library itself is compiled with -fsanitize=fuzzer-no-link,address,undefined by the preset's
# CMAKE_CXX_FLAGS (coverage feedback from the code under test); only the programs link libFuzzer.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "BMM_BUILD_FUZZERS needs clang (libFuzzer); use `cmake --preset fuzz`")
endif()

file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE bmm::bmm bmm::experiments nlohmann_json::nlohmann_json)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  bmm_target_warnings(${name})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  # Replays the seed corpus (and the regression inputs kept there) once: a quick check that every
  # input still passes. Fuzzing proper is tools/fuzz.sh.
  string(REGEX REPLACE "^fuzz_" "" corpus ${name})
  add_test(NAME ${name}:corpus COMMAND ${name} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${corpus})
endforeach()
