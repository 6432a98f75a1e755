find_package(benchmark REQUIRED)
# The counting allocators of the allocation-free tests (bench_latency counts allocations per step).
if(NOT TARGET bmm_counting_allocator)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/counting_allocator ${CMAKE_CURRENT_BINARY_DIR}/counting_allocator)
endif()
# Each bench/bench_*.cpp is its own Google Benchmark program.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  # bmm_internal: the shared private headers (random_stream.hpp); the counting allocators.
  target_link_libraries(${name} PRIVATE bmm::bmm bmm::experiments bmm_internal bmm_counting_allocator benchmark::benchmark_main)
  bmm_target_warnings(${name} INTRINSICS)
  if(BMM_NATIVE)
    target_compile_options(${name} PRIVATE -march=native)
  endif()
endforeach()
