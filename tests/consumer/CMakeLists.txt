# A separate project that uses the installed bmm package the way robot code embeds it.
cmake_minimum_required(VERSION 3.25)
project(bmm_consumer LANGUAGES CXX)
find_package(bmm REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE bmm::bmm)
# A user's own resampler, fitter and reducer injected into both filters.
add_executable(custom_stages custom_stages.cpp)
target_link_libraries(custom_stages PRIVATE bmm::bmm)
