find_package(CLI11 REQUIRED)
# bmm fuse's flags and run loop, shared by the command and the Python package's bmm.fuse (which so
# gives the command's bits); position-independent for the Python extension.
set(fuse_sources common.cpp limits.cpp fuse_setup.cpp filter_setup.cpp fuse_run.cpp fuse_writers.cpp)
list(TRANSFORM fuse_sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/cli/)
add_library(bmm_fuse STATIC ${fuse_sources})
set_target_properties(bmm_fuse PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(bmm_fuse PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(bmm_fuse PUBLIC bmm::bmm CLI11::CLI11 nlohmann_json::nlohmann_json)
bmm_target_warnings(bmm_fuse)

file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM cli_sources ${fuse_sources})
add_executable(bmm_cli ${cli_sources})
set_target_properties(bmm_cli PROPERTIES OUTPUT_NAME bmm)
target_link_libraries(bmm_cli PRIVATE bmm_fuse bmm::experiments)
# The PNG figures of `bmm egi` and `bmm plot-errors` are drawn with cairo (Debian: libcairo2-dev); the
# library does not use it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
target_link_libraries(bmm_cli PRIVATE PkgConfig::CAIRO)
bmm_target_warnings(bmm_cli)
target_compile_definitions(bmm_cli PRIVATE BMM_VERSION="${PROJECT_VERSION}")
# Optional MPI (Debian: libopenmpi-dev): `mpirun -n R bmm sweep ...` splits the grid across ranks. The
# project enables only CXX, and FindMPI's C component needs the C language: the CXX component gives the
# same C API (mpi.h, libmpi), with the deprecated C++ bindings skipped.
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  target_compile_definitions(bmm_cli PRIVATE BMM_WITH_MPI)
  target_link_libraries(bmm_cli PRIVATE MPI::MPI_CXX)
endif()
install(TARGETS bmm_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
