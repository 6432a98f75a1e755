find_package(benchmark REQUIRED)
# Each bench/bench_*.cpp is its own Google Benchmark program.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  # bmm_test_internal: the shared private headers (random_stream.hpp) and tests/counting_allocator.hpp.
  target_link_libraries(${name} PRIVATE bmm::bmm bmm_test_internal benchmark::benchmark_main)
  if(BMM_NATIVE)
    target_compile_options(${name} PRIVATE -march=native)
  endif()
endforeach()
