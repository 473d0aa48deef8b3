cmake_minimum_required(VERSION 3.21)
project(facemuscle VERSION 0.7.0 DESCRIPTION "Pseudo-muscle facial animation for polygon meshes"
        LANGUAGES C)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(FM_BUILD_TESTS "Build the tests and benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(FM_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(FM_BUILD_TOOLS "Build and install the facemuscle command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(FM_INSTALL_PYTHON "Install the Python package with cmake --install" OFF)
option(FM_WERROR "Treat compiler warnings as errors" ${PROJECT_IS_TOP_LEVEL})
option(FM_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)
set(FM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined or thread")
option(FM_COVERAGE "Instrument for line and branch coverage (gcov, read by gcovr)" OFF)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Warnings and sanitizers for everything this project compiles (not for a parent project).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set(FM_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes)
  set(FM_CXX_WARNINGS -Wall -Wextra -Wpedantic)
  if(FM_WERROR)
    list(APPEND FM_WARNINGS -Werror)
    list(APPEND FM_CXX_WARNINGS -Werror)
  endif()
endif()
if(FM_BUILD_FUZZERS)
  # Coverage of the library for the fuzzers (C only: the C++ header test may use another compiler).
  add_compile_options($<$<COMPILE_LANGUAGE:C>:-fsanitize=fuzzer-no-link>)
endif()
if(FM_SANITIZE)
  add_compile_options(-fsanitize=${FM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${FM_SANITIZE})
endif()
if(FM_COVERAGE)
  # Build it as Debug, so that every line and branch counted is one in the source. Atomic
  # counters: the threaded tests would otherwise race on them (gcov then reads negative counts).
  add_compile_options(--coverage -fprofile-update=atomic)
  add_link_options(--coverage)
endif()

# lib/ has one folder per layer (lib/README.md). Each folder is an object library whose include
# path lists only itself and the layers below it, so an upward include fails to compile. All are
# compiled position independent with only the header's symbols visible; both the shared and the
# static library are made from these objects.
set(FM_LAYERS common mesh muscle rig speech face geoface io)
set(FM_LAYER_common_SOURCES alloc.c block.c error.c json.c names.c save_file.c text.c utf8.c version.c)
set(FM_LAYER_common_BELOW)
set(FM_LAYER_mesh_SOURCES builtin_face.c io_obj.c known_landmarks.c landmark_file.c mesh.c prepare.c)
set(FM_LAYER_mesh_BELOW common)
option(FM_FORCE_SCALAR "Evaluate with the scalar reference kernels only" OFF)
set(FM_LAYER_muscle_SOURCES evaluate.c kernel.c kernel_scalar.c muscle.c)
# The fast kernels (lib/muscle/kernel.h): kernel_vector.c compiled once per instruction set, with
# no contraction into fused multiply-adds, so that they stay bit-identical to the scalar ones.
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang" AND CMAKE_SIZEOF_VOID_P EQUAL 8
   AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  list(APPEND FM_LAYER_muscle_SOURCES kernel_avx2.c kernel_avx512.c)
  set_source_files_properties(lib/muscle/kernel_avx2.c PROPERTIES
    COMPILE_OPTIONS "-mavx2;-mfma;-ffp-contract=off")
  set_source_files_properties(lib/muscle/kernel_avx512.c PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mavx512vl;-mavx512dq;-mavx2;-mfma;-ffp-contract=off")
  set(fm_muscle_kernels FM__KERNELS_X86)
elseif(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang"
       AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  list(APPEND FM_LAYER_muscle_SOURCES kernel_neon.c)
  set_source_files_properties(lib/muscle/kernel_neon.c PROPERTIES
    COMPILE_OPTIONS "-ffp-contract=off")
  set(fm_muscle_kernels FM__KERNELS_NEON)
else()
  set(fm_muscle_kernels)
endif()
if(FM_FORCE_SCALAR)
  list(APPEND fm_muscle_kernels FM_FORCE_SCALAR)
endif()
set_source_files_properties(lib/muscle/kernel.c PROPERTIES
  COMPILE_DEFINITIONS "${fm_muscle_kernels}")
set(FM_LAYER_muscle_BELOW common mesh)
set(FM_LAYER_rig_SOURCES arkit.c default_expressions.c default_rig.c expression.c face_frame.c infer_groups.c
  landmark_rig.c rig.c rig_report.c similarity.c box_qp.c solve.c)
set(FM_LAYER_rig_BELOW common mesh muscle)
set(FM_LAYER_speech_SOURCES coarticulation.c io_live_link.c io_track.c phoneme.c track.c viseme.c)
set(FM_LAYER_speech_BELOW common mesh muscle rig)
set(FM_LAYER_face_SOURCES face.c idle.c)
set(FM_LAYER_face_BELOW common mesh muscle rig speech)
set(FM_LAYER_geoface_SOURCES activation_table.c io_waters.c)
set(FM_LAYER_geoface_BELOW common mesh muscle)
set(FM_LAYER_io_SOURCES audio.c gltf_read.c gltf_write.c resample.c rig_file.c)
set(FM_LAYER_io_BELOW common mesh muscle rig speech face)

# No contraction of a * b + c into one rounding anywhere in the library: the fast kernels and
# every normals path promise the reference's bits, and clang contracts by default wherever the
# target has fused multiply-add (AArch64, or x86 with -march=haswell). GCC in ISO C mode does not.
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set(FM_FP_OPTIONS -ffp-contract=off)
endif()
set(FM_LAYER_OBJECTS)
foreach(layer ${FM_LAYERS})
  list(TRANSFORM FM_LAYER_${layer}_SOURCES PREPEND lib/${layer}/)
  add_library(fm_${layer} OBJECT ${FM_LAYER_${layer}_SOURCES})
  set(dirs ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/lib/${layer})
  foreach(below ${FM_LAYER_${layer}_BELOW})
    list(APPEND dirs ${PROJECT_SOURCE_DIR}/lib/${below})
  endforeach()
  # Private, so that no include path leaks from one layer to another.
  target_include_directories(fm_${layer} PRIVATE ${dirs})
  target_compile_definitions(fm_${layer} PRIVATE FM_SHARED_BUILD _POSIX_C_SOURCE=200809L)
  target_compile_options(fm_${layer} PRIVATE ${FM_WARNINGS} ${FM_FP_OPTIONS})
  set_target_properties(fm_${layer} PROPERTIES
    POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  list(APPEND FM_LAYER_OBJECTS $<TARGET_OBJECTS:fm_${layer}>)
endforeach()
# Every private header folder, for the test suites that reach internal helpers.
set(FM_PRIVATE_INCLUDE_DIRS)
foreach(layer ${FM_LAYERS})
  list(APPEND FM_PRIVATE_INCLUDE_DIRS ${PROJECT_SOURCE_DIR}/lib/${layer})
endforeach()

find_library(FM_LIBM m)
add_library(facemuscle SHARED ${FM_LAYER_OBJECTS})
add_library(facemuscle_static STATIC ${FM_LAYER_OBJECTS})
foreach(t facemuscle facemuscle_static)
  target_include_directories(${t} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(FM_LIBM)
    target_link_libraries(${t} PRIVATE m)
  endif()
endforeach()
target_compile_definitions(facemuscle INTERFACE FM_SHARED)
# The ABI promise in the header: while the major version is 0 every minor release may break the
# ABI, so the SONAME carries the minor (libfacemuscle.so.0.2); from 1.0 on, the major alone.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(FM_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(FM_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()
set_target_properties(facemuscle PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${FM_SOVERSION} EXPORT_NAME facemuscle)
# A linker version script names every exported function and tags it with the release that
# added it, so that no symbol escapes by accident and a loader can tell releases apart.
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang" AND NOT APPLE AND NOT WIN32)
  set(FM_VERSION_SCRIPT ${PROJECT_SOURCE_DIR}/lib/facemuscle.map)
  target_link_options(facemuscle PRIVATE "LINKER:--version-script=${FM_VERSION_SCRIPT}")
  set_target_properties(facemuscle PROPERTIES LINK_DEPENDS ${FM_VERSION_SCRIPT})
endif()
set_target_properties(facemuscle_static PROPERTIES
  OUTPUT_NAME facemuscle EXPORT_NAME facemuscle_static)
add_library(facemuscle::facemuscle ALIAS facemuscle)
add_library(facemuscle::facemuscle_static ALIAS facemuscle_static)

# Installation: header, both libraries, a CMake package and a pkg-config file.
install(FILES include/facemuscle/facemuscle.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/facemuscle)
install(TARGETS facemuscle facemuscle_static EXPORT facemuscleTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT facemuscleTargets NAMESPACE facemuscle::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facemuscle)
configure_package_config_file(cmake/facemuscleConfig.cmake.in
  ${PROJECT_BINARY_DIR}/facemuscleConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facemuscle)
# find_package(facemuscle 0.2) accepts 0.2.x only while the major version is 0.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(FM_PACKAGE_COMPATIBILITY SameMinorVersion)
else()
  set(FM_PACKAGE_COMPATIBILITY SameMajorVersion)
endif()
write_basic_package_version_file(${PROJECT_BINARY_DIR}/facemuscleConfigVersion.cmake
  COMPATIBILITY ${FM_PACKAGE_COMPATIBILITY})
install(FILES ${PROJECT_BINARY_DIR}/facemuscleConfig.cmake
  ${PROJECT_BINARY_DIR}/facemuscleConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/facemuscle)
# The .pc file finds its prefix from where it is installed, so `cmake --install --prefix DIR`
# gives a correct file whatever CMAKE_INSTALL_PREFIX was at configure time.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(FM_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  file(RELATIVE_PATH FM_PC_UP "/root/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/root")
  set(FM_PC_PREFIX "\${pcfiledir}/${FM_PC_UP}")
endif()
configure_file(cmake/facemuscle.pc.in ${PROJECT_BINARY_DIR}/facemuscle.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/facemuscle.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

if(FM_BUILD_TESTS)
  enable_testing() # before the examples, which add a smoke test of the demo
endif()
if(FM_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(FM_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
add_subdirectory(python)
if(FM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
