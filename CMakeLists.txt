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

# BMM_NATIVE: the SIMD kernels are compiled per target and chosen at run time either way (cmake/SimdTargets.cmake).
option(BMM_NATIVE "Compile the rest of the library for the host CPU too (-march=native; not portable)" OFF)
option(BMM_BUILD_TESTS "Build the doctest suite" ON)
option(BMM_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(BMM_BUILD_TOOLS "Build the bmm command-line tool" ON)
option(BMM_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang; the fuzz preset)" OFF)
option(BMM_BUILD_PYTHON "Build the Python package bmm (tools/python) when pybind11 and Python 3 are found" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(cmake/Warnings.cmake)
include(cmake/SimdTargets.cmake)

# Every dependency is a Debian package (tools/install-deps.sh installs them all).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(xsimd REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_path(PCG_INCLUDE_DIR pcg_random.hpp REQUIRED)  # libpcg-cpp-dev is header-only, no CMake package

# The library in layers, one target each, a layer linking only the layers below it (docs/architecture.md):
#   kernels <- models <- io, models <- engine; engine + io <- experiments (tools/experiments).
# bmm::bmm is the estimator (kernels, models, io, engine); the experiment machinery (sweeps, synthetic
# data, EGI plot data) is bmm::experiments, linked separately. A layer's src/ is on its own include path
# only; what several layers share privately is a build-tree-only INTERFACE target:
#   bmm_internal     kernels/internal: number formatting, the PCG stream, SIMD block, RNG and dispatch helpers
#   bmm_io_internal  io/internal: printable error text and JSON parse-error messages
add_library(bmm_internal INTERFACE)
target_include_directories(bmm_internal INTERFACE ${PROJECT_SOURCE_DIR}/kernels/internal)
target_include_directories(bmm_internal SYSTEM INTERFACE ${PCG_INCLUDE_DIR} ${xsimd_INCLUDE_DIRS})
target_compile_definitions(bmm_internal INTERFACE ${bmm_simd_definitions})  # for simd_dispatch.hpp
add_library(bmm_io_internal INTERFACE)
target_include_directories(bmm_io_internal INTERFACE ${PROJECT_SOURCE_DIR}/io/internal)
target_link_libraries(bmm_io_internal INTERFACE nlohmann_json::nlohmann_json)

# bmm_add_layer(NAME DIR): target bmm_NAME (alias and exported name bmm::NAME) from DIR/src/*.cpp, public
# headers DIR/include, private headers DIR/src.
function(bmm_add_layer name dir)
  set(target bmm_${name})
  add_library(${target})
  add_library(bmm::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${name})
  file(GLOB layer_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${dir}/src/*.cpp)
  list(FILTER layer_sources EXCLUDE REGEX "_simd\\.cpp$")  # compiled per SIMD target (bmm_add_simd_sources)
  target_sources(${target} PRIVATE ${layer_sources})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/${dir}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/${dir}/src)
  install(DIRECTORY ${dir}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  target_compile_features(${target} PUBLIC cxx_std_20)
  # Public headers use Eigen and the standard library only; SIMD, RNG and JSON stay private.
  target_link_libraries(${target}
    PUBLIC Eigen3::Eigen TBB::tbb
    PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
  # Debian's xsimd target drags in an `xtl` link item that no package provides: use its headers only.
  target_include_directories(${target} SYSTEM PRIVATE $<BUILD_INTERFACE:${PCG_INCLUDE_DIR}> $<BUILD_INTERFACE:${xsimd_INCLUDE_DIRS}>)
  # The library may be built with -march=native (BMM_NATIVE) and its SIMD files are built for several
  # targets (cmake/SimdTargets.cmake); its users' flags are their own. Eigen's alignment of fixed-size
  # members (Bingham holds a Matrix4d) would then differ between the two sides and change class layouts;
  # capping it at 16 bytes (the x86-64 baseline) everywhere keeps the ABI independent of SIMD flags.
  target_compile_definitions(${target} PUBLIC EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
  bmm_target_warnings(${target} PEDANTIC INTRINSICS)
  if(BMM_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
endfunction()

bmm_add_layer(kernels kernels)
target_link_libraries(bmm_kernels PRIVATE $<BUILD_INTERFACE:bmm_internal>)
bmm_add_simd_sources(bmm_kernels DIR kernels LINK bmm_internal)
bmm_add_layer(models models)
target_link_libraries(bmm_models PUBLIC bmm_kernels PRIVATE $<BUILD_INTERFACE:bmm_internal>)
bmm_add_simd_sources(bmm_models DIR models LINK bmm_kernels bmm_internal)
bmm_add_layer(io io)
target_link_libraries(bmm_io PUBLIC bmm_models PRIVATE $<BUILD_INTERFACE:bmm_internal> $<BUILD_INTERFACE:bmm_io_internal>)
bmm_add_layer(engine engine)
target_link_libraries(bmm_engine PUBLIC bmm_models PRIVATE $<BUILD_INTERFACE:bmm_internal>)
bmm_add_simd_sources(bmm_engine DIR engine LINK bmm_models bmm_internal)
bmm_add_layer(experiments tools/experiments)
target_link_libraries(bmm_experiments PUBLIC bmm_engine bmm_io
  PRIVATE $<BUILD_INTERFACE:bmm_internal> $<BUILD_INTERFACE:bmm_io_internal>)

# The umbrella of find_package(bmm) users: the estimator's four layers.
add_library(bmm INTERFACE)
add_library(bmm::bmm ALIAS bmm)
set_target_properties(bmm PROPERTIES EXPORT_NAME bmm)
target_link_libraries(bmm INTERFACE bmm_kernels bmm_models bmm_io bmm_engine)

install(TARGETS bmm bmm_kernels bmm_models bmm_io bmm_engine bmm_experiments EXPORT bmmTargets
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
if(BMM_BUILD_PYTHON)
  add_subdirectory(tools/python)  # after tests: its pytest suite is a CTest test
endif()
if(BMM_BUILD_FUZZERS)
  enable_testing()  # tests/fuzz registers a replay of each seed corpus
  add_subdirectory(tests/fuzz)
endif()
