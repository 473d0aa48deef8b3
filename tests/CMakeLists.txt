find_path(CMOCKA_INCLUDE_DIR cmocka.h)
find_library(CMOCKA_LIBRARY cmocka)
if(NOT CMOCKA_INCLUDE_DIR OR NOT CMOCKA_LIBRARY)
  message(FATAL_ERROR "cmocka not found: install libcmocka-dev, or configure with -DFM_BUILD_TESTS=OFF")
endif()

# Reference face data lives beside the project, never inside it; tests skip when it is absent.
get_filename_component(fm_facedata_default "${PROJECT_SOURCE_DIR}/../shared/facedata" ABSOLUTE)
set(FM_FACEDATA_DIR "${fm_facedata_default}" CACHE PATH "Folder of the reference face data")

# One cmocka suite per library module, each run by ctest. Linked statically, so that suites can
# also reach the library's private helpers.
function(fm_add_test name)
  add_executable(${name} ${name}.c fm_test.c)
  target_link_libraries(${name} PRIVATE facemuscle_static)
  target_include_directories(${name} PRIVATE ${CMOCKA_INCLUDE_DIR} ${FM_PRIVATE_INCLUDE_DIRS}
    ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${CMOCKA_LIBRARY} m Threads::Threads)
  # The suites' own reference computations round as the library does (no contraction).
  target_compile_options(${name} PRIVATE ${FM_WARNINGS} ${FM_FP_OPTIONS})
  target_compile_definitions(${name} PRIVATE
    FM_FACEDATA_DIR="${FM_FACEDATA_DIR}" FM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    FM_TEST_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}" _POSIX_C_SOURCE=200809L)
  add_test(NAME ${name} COMMAND ${name})
  if(CMAKE_CROSSCOMPILING)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT FM_TEST_NO_THREADS=1)
  endif()
endfunction()

find_package(Threads REQUIRED)
foreach(t test_common test_text test_mesh test_muscle test_kernel test_kernel_dispatch test_io_obj test_io_waters test_builtin_face
    test_rig test_expression test_face test_phoneme
    test_track test_io_track test_normals test_prepare test_infer_groups test_landmark_rig
    test_rig_file test_save_file test_input_limits test_utf8_rules test_alloc_failures test_threads
    test_shape test_arkit test_live_link test_gltf_write test_gltf_read test_solve test_audio test_idle test_face_parts)
  fm_add_test(${t})
endforeach()

# The espeak-ng map against espeak-ng itself, when its library is installed (.ci/run installs
# it); without it the test is not built and says so.
find_path(FM_TEST_ESPEAK_INCLUDE_DIR espeak-ng/speak_lib.h)
find_library(FM_TEST_ESPEAK_LIBRARY espeak-ng)
if(FM_TEST_ESPEAK_INCLUDE_DIR AND FM_TEST_ESPEAK_LIBRARY)
  fm_add_test(test_espeak)
  target_include_directories(test_espeak PRIVATE ${FM_TEST_ESPEAK_INCLUDE_DIR})
  target_link_libraries(test_espeak PRIVATE ${FM_TEST_ESPEAK_LIBRARY})
else()
  message(STATUS "libespeak-ng not found: test_espeak is skipped (apt-get install libespeak-ng-dev)")
endif()

# The public header must also be valid C++.
enable_language(CXX)
add_executable(test_cxx test_cxx.cpp)
set_target_properties(test_cxx PROPERTIES CXX_STANDARD 11 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
target_compile_options(test_cxx PRIVATE ${FM_CXX_WARNINGS})
target_link_libraries(test_cxx PRIVATE facemuscle)
add_test(NAME test_cxx COMMAND test_cxx)

# Only the header's fm_ functions may be exported by the shared library.
add_test(NAME exported_symbols
  COMMAND ${CMAKE_COMMAND} -DLIBRARY=$<TARGET_FILE:facemuscle>
          -DHEADER=${PROJECT_SOURCE_DIR}/include/facemuscle/facemuscle.h
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.cmake)

# The ABI against the committed baseline of this version (tests/abi/README.md): prototypes,
# struct layouts, constants, SONAME and exported symbols with their version node.
find_package(Python3 COMPONENTS Interpreter)
find_program(FM_READELF readelf)
if(Python3_Interpreter_FOUND AND FM_READELF AND FM_VERSION_SCRIPT AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME abi_baseline
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/abi/abi_check.py
            --cc ${CMAKE_C_COMPILER} --header ${PROJECT_SOURCE_DIR}/include/facemuscle/facemuscle.h
            --library $<TARGET_FILE:facemuscle> --map ${FM_VERSION_SCRIPT}
            --baseline-dir ${CMAKE_CURRENT_SOURCE_DIR}/abi)
else()
  message(STATUS "python3, readelf or a version script missing, or a cross build: the ABI "
                 "baseline check is skipped")
endif()

# Every public function with each pointer argument NULL in turn, struct sizes under 4, bad
# strides and values (tests/bad_args/): the test is written from the header and a table of
# rules at build time, so a function added to the header without rules fails it.
if(Python3_Interpreter_FOUND)
  set(fm_bad_args_c ${CMAKE_CURRENT_BINARY_DIR}/test_bad_args.c)
  add_custom_command(OUTPUT ${fm_bad_args_c}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/bad_args/bad_args.py
            --cc ${CMAKE_C_COMPILER} --header ${PROJECT_SOURCE_DIR}/include/facemuscle/facemuscle.h
            --rules ${CMAKE_CURRENT_SOURCE_DIR}/bad_args/bad_args.rules --out ${fm_bad_args_c}
    DEPENDS bad_args/bad_args.py bad_args/bad_args.rules abi/abi_check.py
            ${PROJECT_SOURCE_DIR}/include/facemuscle/facemuscle.h)
  add_executable(test_bad_args ${fm_bad_args_c} bad_args/bad_args_fixture.c fm_test.c)
  target_link_libraries(test_bad_args PRIVATE facemuscle_static ${CMOCKA_LIBRARY} m
                        Threads::Threads)
  target_include_directories(test_bad_args PRIVATE ${CMOCKA_INCLUDE_DIR}
    ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/bad_args)
  target_compile_options(test_bad_args PRIVATE ${FM_WARNINGS})
  target_compile_definitions(test_bad_args PRIVATE
    FM_FACEDATA_DIR="${FM_FACEDATA_DIR}" FM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    FM_TEST_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}" _POSIX_C_SOURCE=200809L)
  add_test(NAME test_bad_args COMMAND test_bad_args)
else()
  message(STATUS "python3 not found: test_bad_args is skipped")
endif()

# No layer calls one above it, even through the public header (lib/README.md).
find_program(NM nm)
if(Python3_Interpreter_FOUND AND NM AND NOT CMAKE_CROSSCOMPILING)
  set(fm_layer_args)
  foreach(layer ${FM_LAYERS})
    string(JOIN "+" below ${FM_LAYER_${layer}_BELOW})
    list(APPEND fm_layer_args "${layer}=${below}@$<JOIN:$<TARGET_OBJECTS:fm_${layer}>,,>")
  endforeach()
  add_test(NAME layering
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layering_check.py --nm ${NM}
            ${fm_layer_args})
endif()

# The benchmarks are programs that print figures, not tests. Their own loops (the baselines an
# engine would write) are compiled for this CPU when the compiler can and the build is native.
include(CheckCCompilerFlag)
check_c_compiler_flag(-march=native FM_BENCH_HAS_MARCH_NATIVE)
set(fm_bench_native)
if(FM_BENCH_HAS_MARCH_NATIVE AND NOT CMAKE_CROSSCOMPILING)
  set(fm_bench_native -march=native)
endif()
foreach(b bench_speech bench_evaluate bench_crowd bench_solve)
  add_executable(${b} bench/${b}.c)
  target_link_libraries(${b} PRIVATE facemuscle_static m Threads::Threads)
  target_compile_options(${b} PRIVATE ${FM_WARNINGS} ${fm_bench_native})
  target_compile_definitions(${b} PRIVATE _POSIX_C_SOURCE=200809L)
endforeach()
target_compile_definitions(bench_evaluate PRIVATE FM_FACEDATA_DIR="${FM_FACEDATA_DIR}")
target_compile_definitions(bench_solve PRIVATE FM_FACEDATA_DIR="${FM_FACEDATA_DIR}")
# The crowd case is timed by bench_crowd alone and as a case of bench_evaluate.
target_sources(bench_crowd PRIVATE bench/crowd.c)
target_sources(bench_evaluate PRIVATE bench/crowd.c)

# Fuzz targets (tests/fuzz): one per parser and per create function that takes caller data.
set(FM_FUZZ_TARGETS fuzz_obj fuzz_waters fuzz_track fuzz_rig fuzz_landmarks fuzz_names
    fuzz_mesh_desc fuzz_muscles_desc fuzz_rig_desc fuzz_solver_desc fuzz_gltf fuzz_live_link
    fuzz_wav fuzz_idle_desc)
# With FM_BUILD_FUZZERS (clang), libFuzzer programs that run until stopped (.ci/run gives each a
# short pass).
if(FM_BUILD_FUZZERS)
  foreach(f ${FM_FUZZ_TARGETS})
    add_executable(${f} fuzz/${f}.c)
    target_compile_options(${f} PRIVATE -fsanitize=fuzzer,address,undefined ${FM_WARNINGS})
    target_link_options(${f} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${f} PRIVATE facemuscle_static m)
    target_compile_definitions(${f} PRIVATE _POSIX_C_SOURCE=200809L)
  endforeach()
endif()

# Every build replays each target's committed corpus (tests/fuzz/corpus/<target>) with every
# allocation failure point of every input: through tests/fuzz/replay.c where there is no
# libFuzzer, through the fuzzer itself (-runs=0) in a fuzzer build.
foreach(f ${FM_FUZZ_TARGETS})
  string(REGEX REPLACE "^fuzz_" "" fm_fuzz_short ${f})
  set(fm_fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${f})
  if(FM_BUILD_FUZZERS)
    add_test(NAME fuzz_replay_${fm_fuzz_short} COMMAND ${f} -runs=0 ${fm_fuzz_corpus})
    set_tests_properties(fuzz_replay_${fm_fuzz_short} PROPERTIES
      ENVIRONMENT FM_FUZZ_EVERY_FAILURE=1)
  else()
    add_executable(${f}_replay fuzz/${f}.c fuzz/replay.c)
    target_link_libraries(${f}_replay PRIVATE facemuscle_static m)
    target_compile_options(${f}_replay PRIVATE ${FM_WARNINGS})
    target_compile_definitions(${f}_replay PRIVATE _POSIX_C_SOURCE=200809L)
    add_test(NAME fuzz_replay_${fm_fuzz_short} COMMAND ${f}_replay ${fm_fuzz_corpus})
  endif()
endforeach()

# The Python package's unittest suite, against this build's shared library (found through
# FACEMUSCLE_LIBRARY, so the build folder may have any name). Not in sanitizer or fuzzer
# builds: their library cannot be loaded into an interpreter that was not built with them.
if(FM_SANITIZE OR FM_BUILD_FUZZERS OR CMAKE_CROSSCOMPILING)
  message(STATUS "FM_SANITIZE, FM_BUILD_FUZZERS or a cross build: the Python package's tests are "
                 "skipped")
elseif(Python3_Interpreter_FOUND)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE fm_no_numpy
    OUTPUT_QUIET ERROR_QUIET)
  if(fm_no_numpy)
    message(STATUS "${Python3_EXECUTABLE} has no numpy: the Python package's numpy tests will "
                   "skip (configure with -DPython3_EXECUTABLE=<a python3 with numpy> to run them)")
  endif()
  add_test(NAME python_unittest
    COMMAND ${Python3_EXECUTABLE} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/python
            -t ${CMAKE_CURRENT_SOURCE_DIR}/python -v)
  set_tests_properties(python_unittest PROPERTIES
    ENVIRONMENT "FACEMUSCLE_LIBRARY=$<TARGET_FILE:facemuscle>;PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # facemuscle.gltf (the Python binding of the glTF writer), read back by tests/gltf/readback.py
  add_test(NAME python_gltf
    COMMAND ${Python3_EXECUTABLE} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/gltf
            -p "test_*.py" -v)
  set_tests_properties(python_gltf PROPERTIES
    ENVIRONMENT "FACEMUSCLE_LIBRARY=$<TARGET_FILE:facemuscle>;PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
else()
  message(STATUS "python3 not found: the Python package's tests are skipped")
endif()

# glTF files read back (tests/gltf/README.md): gltf_write_cases bakes the default rig into
# every form and kind of file with the library's own frames beside them; readback.py poses
# each file as the glTF 2.0 specification says and compares. python3 runs the reader only.
add_executable(gltf_write_cases gltf/write_cases.c)
target_link_libraries(gltf_write_cases PRIVATE facemuscle_static m)
target_compile_options(gltf_write_cases PRIVATE ${FM_WARNINGS})
add_test(NAME gltf_write_cases
  COMMAND gltf_write_cases ${CMAKE_CURRENT_BINARY_DIR}/gltf-cases)
set_tests_properties(gltf_write_cases PROPERTIES FIXTURES_SETUP fm_gltf_cases)
if(Python3_Interpreter_FOUND)
  add_test(NAME gltf_readback
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/gltf/readback.py
            ${CMAKE_CURRENT_BINARY_DIR}/gltf-cases)
  set_tests_properties(gltf_readback PROPERTIES FIXTURES_REQUIRED fm_gltf_cases
    ENVIRONMENT PYTHONDONTWRITEBYTECODE=1)
else()
  message(STATUS "python3 not found: the glTF readback (gltf_readback) is skipped")
endif()
