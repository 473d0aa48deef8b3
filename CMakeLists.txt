cmake_minimum_required(VERSION 3.21)
project(facemuscle VERSION 0.1.0 DESCRIPTION "Pseudo-muscle facial animation for polygon meshes"
        LANGUAGES C)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(FM_BUILD_TESTS "Build the tests and benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(FM_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(FM_WERROR "Treat compiler warnings as errors" ${PROJECT_IS_TOP_LEVEL})
option(FM_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)
set(FM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")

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

set(FM_SOURCES
  lib/activation_table.c
  lib/alloc.c
  lib/block.c
  lib/builtin_face.c
  lib/coarticulation.c
  lib/default_expressions.c
  lib/default_rig.c
  lib/error.c
  lib/evaluate.c
  lib/expression.c
  lib/face.c
  lib/io_obj.c
  lib/io_track.c
  lib/io_waters.c
  lib/json.c
  lib/kernel_scalar.c
  lib/mesh.c
  lib/muscle.c
  lib/names.c
  lib/phoneme.c
  lib/rig.c
  lib/text.c
  lib/track.c
  lib/version.c
  lib/viseme.c)

# Compiled once, position independent, with only the header's symbols visible; both the
# shared and the static library are made from these objects.
add_library(facemuscle_objects OBJECT ${FM_SOURCES})
target_include_directories(facemuscle_objects PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_compile_definitions(facemuscle_objects PRIVATE FM_SHARED_BUILD _POSIX_C_SOURCE=200809L)
target_compile_options(facemuscle_objects PRIVATE ${FM_WARNINGS})
set_target_properties(facemuscle_objects PROPERTIES
  POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

find_library(FM_LIBM m)
add_library(facemuscle SHARED $<TARGET_OBJECTS:facemuscle_objects>)
add_library(facemuscle_static STATIC $<TARGET_OBJECTS:facemuscle_objects>)
foreach(t facemuscle facemuscle_static)
  target_include_directories(${t} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(FM_LIBM)
    target_link_libraries(${t} PRIVATE m)
  endif()
endforeach()
target_compile_definitions(facemuscle INTERFACE FM_SHARED)
set_target_properties(facemuscle PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR} EXPORT_NAME facemuscle)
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
write_basic_package_version_file(${PROJECT_BINARY_DIR}/facemuscleConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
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
if(FM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
