# Run-time SIMD dispatch (kernels/internal/simd_dispatch.hpp): every SIMD translation unit, a layer's
# src/*_simd.cpp, is compiled once per target in BMM_SIMD_TARGETS with that target's -march.
#
# bmm_add_simd_sources(<layer target> LINK <targets>... ) adds the layer's src/*_simd.cpp: per
# target an OBJECT library (BMM_SIMD_NS=simd_<target>), its objects partially linked (ld -r) into one
# relocatable object whose only global symbols are those naming namespace bmm::simd_<target> (its
# functions, and member templates specialized for its Tag): every other
# definition, including the inline functions and template instances of Eigen, xsimd and the standard
# library that the target's flags compiled, becomes local (objcopy), and the COMDAT groups that would
# let the final link keep one target's copy for all are dissolved. That object is a source of the layer.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(bmm_simd_all_targets sse2 sse4 avx2 avx512)
  set(bmm_simd_baseline sse2)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(bmm_simd_all_targets neon)
  set(bmm_simd_baseline neon)
else()
  message(FATAL_ERROR "bmm's SIMD kernels are built for x86-64 and aarch64, not ${CMAKE_SYSTEM_PROCESSOR}")
endif()
set(BMM_SIMD_TARGETS "${bmm_simd_all_targets}" CACHE STRING
    "SIMD targets compiled for run-time dispatch (x86-64: sse2 sse4 avx2 avx512; aarch64: neon); the baseline is always compiled")
set(bmm_simd_targets ${BMM_SIMD_TARGETS})
list(APPEND bmm_simd_targets ${bmm_simd_baseline})
list(REMOVE_DUPLICATES bmm_simd_targets)
foreach(t ${bmm_simd_targets})
  if(NOT t IN_LIST bmm_simd_all_targets)
    message(FATAL_ERROR "BMM_SIMD_TARGETS: '${t}' is not a target of ${CMAKE_SYSTEM_PROCESSOR} (expected some of ${bmm_simd_all_targets})")
  endif()
endforeach()
message(STATUS "bmm SIMD targets: ${bmm_simd_targets}")

set(bmm_simd_flags_sse2 -march=x86-64 -mtune=generic)
set(bmm_simd_flags_sse4 -march=x86-64-v2 -mtune=generic)
set(bmm_simd_flags_avx2 -march=x86-64-v3 -mtune=generic)
set(bmm_simd_flags_avx512 -march=x86-64-v4 -mtune=generic)
set(bmm_simd_flags_neon "")

# BMM_SIMD_HAVE_<TARGET> for the dispatching translation units.
set(bmm_simd_definitions)
foreach(t sse4 avx2 avx512)
  string(TOUPPER ${t} T)
  if(t IN_LIST bmm_simd_targets)
    list(APPEND bmm_simd_definitions BMM_SIMD_HAVE_${T}=1)
  else()
    list(APPEND bmm_simd_definitions BMM_SIMD_HAVE_${T}=0)
  endif()
endforeach()

function(bmm_add_simd_sources layer)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "DIR" "LINK")
  file(GLOB sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${arg_DIR}/src/*_simd.cpp)
  if(NOT sources)
    return()
  endif()
  foreach(t ${bmm_simd_targets})
    set(objects ${layer}_simd_${t})
    add_library(${objects} OBJECT ${sources})
    set_target_properties(${objects} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_include_directories(${objects} PRIVATE ${PROJECT_SOURCE_DIR}/${arg_DIR}/include ${PROJECT_SOURCE_DIR}/${arg_DIR}/src)
    target_include_directories(${objects} SYSTEM PRIVATE ${PCG_INCLUDE_DIR} ${xsimd_INCLUDE_DIRS})
    target_link_libraries(${objects} PRIVATE Eigen3::Eigen TBB::tbb ${arg_LINK})
    target_compile_features(${objects} PRIVATE cxx_std_20)
    target_compile_definitions(${objects} PRIVATE BMM_SIMD_NS=simd_${t} ${bmm_simd_definitions}
                               EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
    target_compile_options(${objects} PRIVATE ${bmm_simd_flags_${t}})
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # Static locals of inline functions as weak symbols, not STB_GNU_UNIQUE (which objcopy keeps global).
      target_compile_options(${objects} PRIVATE -fno-gnu-unique)
    endif()
    bmm_target_warnings(${objects} PEDANTIC INTRINSICS)
    string(LENGTH "simd_${t}" length)
    set(relocatable ${CMAKE_CURRENT_BINARY_DIR}/${objects}.o)
    add_custom_command(OUTPUT ${relocatable}
      COMMAND ${CMAKE_LINKER} -r -o ${relocatable}.partial $<TARGET_OBJECTS:${objects}>
      COMMAND ${CMAKE_OBJCOPY} --wildcard "--keep-global-symbol=*${length}simd_${t}*"
              --remove-section=.group ${relocatable}.partial ${relocatable}
      COMMAND ${CMAKE_COMMAND} -E remove ${relocatable}.partial
      DEPENDS ${objects} $<TARGET_OBJECTS:${objects}>
      COMMENT "Partially linking the ${t} objects of ${layer}"
      COMMAND_EXPAND_LISTS VERBATIM)
    target_sources(${layer} PRIVATE ${relocatable})
  endforeach()
endfunction()
