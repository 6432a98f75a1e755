cmake_minimum_required(VERSION 3.25)
project(bmm VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Bingham mixture models for multi-view orientation estimation")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BMM_NATIVE "Compile the SIMD kernels for the host CPU (-march=native)" ON)
option(BMM_BUILD_TESTS "Build the doctest suite" ON)
option(BMM_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(BMM_BUILD_TOOLS "Build the bmm command-line tool" ON)
option(BMM_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang; the fuzz preset)" OFF)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(cmake/Warnings.cmake)

# Every dependency is a Debian package (tools/install-deps.sh installs them all).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(xsimd REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_path(PCG_INCLUDE_DIR pcg_random.hpp REQUIRED)  # libpcg-cpp-dev is header-only, no CMake package

# One library, layered by folder: kernels <- models <- io <- engine (see docs/architecture.md).
add_library(bmm)
add_library(bmm::bmm ALIAS bmm)
set_target_properties(bmm PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME bmm)
foreach(layer kernels models io engine)
  if(NOT EXISTS ${PROJECT_SOURCE_DIR}/${layer}/include)
    continue()  # a layer with no code yet
  endif()
  file(GLOB layer_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${layer}/src/*.cpp)
  target_sources(bmm PRIVATE ${layer_sources})
  target_include_directories(bmm PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/${layer}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_include_directories(bmm PRIVATE ${PROJECT_SOURCE_DIR}/${layer}/src)
  install(DIRECTORY ${layer}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
target_compile_features(bmm PUBLIC cxx_std_20)
# Public headers use Eigen and the standard library only; SIMD, RNG and JSON stay private.
target_link_libraries(bmm
  PUBLIC Eigen3::Eigen TBB::tbb
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
# Debian's xsimd target drags in an `xtl` link item that no package provides: use its headers only.
target_include_directories(bmm SYSTEM PRIVATE $<BUILD_INTERFACE:${PCG_INCLUDE_DIR}> $<BUILD_INTERFACE:${xsimd_INCLUDE_DIRS}>)
# The library is built with -march=native, its users usually are not. Eigen's alignment of fixed-size
# members (Bingham holds a Matrix4d) would then differ between the two sides and change class layouts;
# capping it at 16 bytes (the x86-64 baseline) everywhere keeps the ABI independent of SIMD flags.
target_compile_definitions(bmm PUBLIC EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
bmm_target_warnings(bmm PEDANTIC INTRINSICS)
if(BMM_NATIVE)
  target_compile_options(bmm PRIVATE -march=native)
endif()

install(TARGETS bmm EXPORT bmmTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT bmmTargets NAMESPACE bmm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bmm)
configure_package_config_file(cmake/bmmConfig.cmake.in ${PROJECT_BINARY_DIR}/bmmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bmm)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/bmmConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/bmmConfig.cmake ${PROJECT_BINARY_DIR}/bmmConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bmm)

include(cmake/Docs.cmake)  # the `docs` target (Doxygen API reference)

if(BMM_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(BMM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BMM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(BMM_BUILD_FUZZERS)
  enable_testing()  # tests/fuzz registers a replay of each seed corpus
  add_subdirectory(tests/fuzz)
endif()
