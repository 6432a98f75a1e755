# The counting allocators (counting_allocator.hpp), for the tests and benchmarks that prove a path
# allocates nothing. Header only: include it in exactly one translation unit of an executable.
add_library(bmm_counting_allocator INTERFACE)
target_include_directories(bmm_counting_allocator INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
