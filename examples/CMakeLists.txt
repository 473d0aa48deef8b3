# Small standalone programs, one per concept, linked like any user would link the library.
add_executable(fm-patch muscle_patch.c)
target_link_libraries(fm-patch PRIVATE facemuscle::facemuscle m)
target_compile_options(fm-patch PRIVATE ${FM_WARNINGS})

add_executable(fm-geoface geoface.c)
target_link_libraries(fm-geoface PRIVATE facemuscle::facemuscle)
target_compile_options(fm-geoface PRIVATE ${FM_WARNINGS})

# The README's first command: the built-in face as a shaded animation (GIF and PNG key frames,
# drawn by the software renderer render.c, or as wire frames by face_view.c with --wire, and
# written by the dependency-free image writers).
add_executable(fm-demo demo.c own_mesh.c render.c face_view.c canvas.c image_write.c)
target_link_libraries(fm-demo PRIVATE facemuscle::facemuscle m)
target_compile_options(fm-demo PRIVATE ${FM_WARNINGS})

if(FM_BUILD_TESTS)
  # The demo runs end to end on a small frame and must write its GIF and every key frame.
  add_test(NAME fm_demo_smoke
    COMMAND ${CMAKE_COMMAND} -DDEMO=$<TARGET_FILE:fm-demo> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/smoke
            -P ${CMAKE_CURRENT_SOURCE_DIR}/demo_smoke.cmake)
  # And on a mesh of its own: the MediaPipe face of the reference data, when it is there.
  get_filename_component(fm_mediapipe
    "${PROJECT_SOURCE_DIR}/../shared/facedata/mediapipe/canonical_face_model.obj" ABSOLUTE)
  if(EXISTS "${fm_mediapipe}")
    add_test(NAME fm_demo_own_mesh_smoke
      COMMAND ${CMAKE_COMMAND} -DDEMO=$<TARGET_FILE:fm-demo>
              -DOUT=${CMAKE_CURRENT_BINARY_DIR}/smoke-own-mesh
              "-DARGS=--mesh;${fm_mediapipe};--landmarks;mediapipe"
              -P ${CMAKE_CURRENT_SOURCE_DIR}/demo_smoke.cmake)
  endif()
  # The renderer on the built-in face (tests/test_render.c, a cmocka suite): coverage, colour
  # ranges, a smile's changes, determinism, bad arguments, and no background through an open
  # mouth.
  find_path(CMOCKA_INCLUDE_DIR cmocka.h)
  find_library(CMOCKA_LIBRARY cmocka)
  add_executable(test_render ${PROJECT_SOURCE_DIR}/tests/test_render.c
                             ${PROJECT_SOURCE_DIR}/tests/fm_test.c render.c image_write.c canvas.c)
  target_include_directories(test_render PRIVATE ${PROJECT_SOURCE_DIR}/tests
                                                 ${CMAKE_CURRENT_SOURCE_DIR} ${CMOCKA_INCLUDE_DIR})
  target_link_libraries(test_render PRIVATE facemuscle::facemuscle ${CMOCKA_LIBRARY} m)
  target_compile_options(test_render PRIVATE ${FM_WARNINGS})
  target_compile_definitions(test_render PRIVATE FM_FACEDATA_DIR="${FM_FACEDATA_DIR}"
    _POSIX_C_SOURCE=200809L)
  add_test(NAME test_render COMMAND test_render)
endif()

# Text in, talking face out: espeak-ng speaks, its phoneme events become a track that drives the
# built-in face, drawn as fm-demo draws it; ffmpeg (when found at run time) makes say.mp4.
# Optional: built only when libespeak-ng is found (the library itself never uses it).
find_path(FM_ESPEAK_INCLUDE_DIR espeak-ng/speak_lib.h)
find_library(FM_ESPEAK_LIBRARY espeak-ng)
if(FM_ESPEAK_INCLUDE_DIR AND FM_ESPEAK_LIBRARY)
  add_executable(fm-say say.c speak.c cli.c own_mesh.c render.c face_view.c canvas.c
                        image_write.c)
  target_include_directories(fm-say PRIVATE ${FM_ESPEAK_INCLUDE_DIR})
  target_link_libraries(fm-say PRIVATE facemuscle::facemuscle m ${FM_ESPEAK_LIBRARY})
  target_compile_options(fm-say PRIVATE ${FM_WARNINGS})
  if(FM_BUILD_TESTS)
    # A short sentence end to end: WAV, phoneme track (read back by the program), frames, and
    # say.mp4 when ffmpeg is there.
    find_program(FM_FFMPEG ffmpeg)
    add_test(NAME fm_say_smoke
      COMMAND ${CMAKE_COMMAND} -DSAY=$<TARGET_FILE:fm-say> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/say-smoke
              -DFFMPEG=${FM_FFMPEG} -P ${CMAKE_CURRENT_SOURCE_DIR}/say_smoke.cmake)
  endif()
else()
  message(STATUS "libespeak-ng not found: fm-say is not built (apt-get install libespeak-ng-dev)")
endif()

# Lip sync from recorded speech: PocketSphinx listens to a WAV (with its transcript, or
# without) and the face talks (fm-sync); fm-sync-bench measures that against espeak-ng's own
# phoneme times. Optional: built only when PocketSphinx is found (libpocketsphinx-dev and
# pocketsphinx-en-us); the library itself never uses it. With espeak-ng too, fm-sync spells the
# words the dictionary lacks, and fm-sync-bench needs it for its ground truth.
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(FM_POCKETSPHINX QUIET pocketsphinx)
endif()
if(FM_POCKETSPHINX_FOUND)
  pkg_get_variable(FM_POCKETSPHINX_MODELDIR pocketsphinx modeldir)
  # listen.c writes its files all or nothing through cli.c, which fm-sync and fm-sync-bench
  # get from here.
  add_library(fm_listen STATIC listen.c cli.c)
  target_include_directories(fm_listen SYSTEM PUBLIC ${FM_POCKETSPHINX_INCLUDE_DIRS})
  target_include_directories(fm_listen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fm_listen PUBLIC facemuscle::facemuscle ${FM_POCKETSPHINX_LINK_LIBRARIES})
  target_compile_definitions(fm_listen PRIVATE
    LISTEN_MODEL_DIR="${FM_POCKETSPHINX_MODELDIR}/en-us")
  target_compile_options(fm_listen PRIVATE ${FM_WARNINGS})
  add_executable(fm-sync sync.c own_mesh.c render.c face_view.c canvas.c image_write.c)
  target_link_libraries(fm-sync PRIVATE fm_listen m)
  target_compile_options(fm-sync PRIVATE ${FM_WARNINGS})
  if(FM_BUILD_TESTS)
    # A sentence espeak-ng speaks (when there) into a WAV: fm-sync listens with and without
    # the transcript and must write every output; bad usage and a file that is no WAV fail.
    # fm-say makes the WAV.
    find_program(FM_FFMPEG ffmpeg)
    set(fm_sync_say)
    if(TARGET fm-say)
      set(fm_sync_say $<TARGET_FILE:fm-say>)
    endif()
    add_test(NAME fm_sync_smoke
      COMMAND ${CMAKE_COMMAND} -DSYNC=$<TARGET_FILE:fm-sync> -DSAY=${fm_sync_say}
              -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sync-smoke -DFFMPEG=${FM_FFMPEG}
              -P ${CMAKE_CURRENT_SOURCE_DIR}/sync_smoke.cmake)
    set_tests_properties(fm_sync_smoke PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP: ")
  endif()
  if(FM_ESPEAK_INCLUDE_DIR AND FM_ESPEAK_LIBRARY)
    target_sources(fm_listen PRIVATE speak.c)
    target_include_directories(fm_listen PUBLIC ${FM_ESPEAK_INCLUDE_DIR})
    target_link_libraries(fm_listen PUBLIC ${FM_ESPEAK_LIBRARY})
    target_compile_definitions(fm_listen PUBLIC LISTEN_ESPEAK)
    add_executable(fm-sync-bench sync_bench.c)
    target_include_directories(fm-sync-bench PRIVATE ${FM_ESPEAK_INCLUDE_DIR})
    target_link_libraries(fm-sync-bench PRIVATE fm_listen m)
    target_compile_options(fm-sync-bench PRIVATE ${FM_WARNINGS})
    if(FM_BUILD_TESTS)
      # The listener on speech with a known answer (tests/test_listen.c), a cmocka suite.
      find_path(CMOCKA_INCLUDE_DIR cmocka.h)
      find_library(CMOCKA_LIBRARY cmocka)
      add_executable(test_listen ${PROJECT_SOURCE_DIR}/tests/test_listen.c
                                 ${PROJECT_SOURCE_DIR}/tests/fm_test.c)
      target_include_directories(test_listen PRIVATE ${PROJECT_SOURCE_DIR}/tests
                                                     ${CMOCKA_INCLUDE_DIR})
      target_link_libraries(test_listen PRIVATE fm_listen ${CMOCKA_LIBRARY} m)
      target_compile_options(test_listen PRIVATE ${FM_WARNINGS})
      target_compile_definitions(test_listen PRIVATE FM_FACEDATA_DIR="${FM_FACEDATA_DIR}"
        _POSIX_C_SOURCE=200809L)
      add_test(NAME test_listen COMMAND test_listen)
      # The benchmark's metrics on the truth against itself and a shifted copy (no listening).
      add_test(NAME fm_sync_bench_metrics COMMAND fm-sync-bench --check-metrics)
    endif()
  else()
    message(STATUS "libespeak-ng not found: test_listen is skipped, fm-sync-bench not built")
  endif()
else()
  message(STATUS "PocketSphinx not found: fm-sync and test_listen are not built "
                 "(apt-get install libpocketsphinx-dev pocketsphinx-en-us)")
endif()

# libfacemuscle from C++17: the C header used directly, with RAII wrappers of the example's own.
enable_language(CXX)
add_executable(fm-cxx cxx_face.cpp)
set_target_properties(fm-cxx PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
target_link_libraries(fm-cxx PRIVATE facemuscle::facemuscle)
target_compile_options(fm-cxx PRIVATE ${FM_CXX_WARNINGS})

# A rig baked into glTF 2.0 (GLB, or .gltf + .bin): morph targets, joints, an animation.
add_executable(fm-bake bake.c)
target_link_libraries(fm-bake PRIVATE facemuscle::facemuscle)
target_compile_options(fm-bake PRIVATE ${FM_WARNINGS})
# --say (an animation from a line of text) speaks through espeak-ng, as fm-say does.
if(FM_ESPEAK_INCLUDE_DIR AND FM_ESPEAK_LIBRARY)
  target_sources(fm-bake PRIVATE speak.c cli.c)
  target_include_directories(fm-bake PRIVATE ${FM_ESPEAK_INCLUDE_DIR})
  target_link_libraries(fm-bake PRIVATE m ${FM_ESPEAK_LIBRARY})
  target_compile_definitions(fm-bake PRIVATE FM_BAKE_SPEAK)
  if(FM_BUILD_TESTS)
    add_test(NAME fm_bake_say
      COMMAND ${CMAKE_COMMAND} -DBAKE=$<TARGET_FILE:fm-bake> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/bake-say
              -P ${CMAKE_CURRENT_SOURCE_DIR}/bake_say_smoke.cmake)
  endif()
endif()

# An engine's frame loop: one shared rig, many faces, worker threads, a counting allocator.
find_package(Threads REQUIRED)
add_executable(fm-engine engine.c)
target_link_libraries(fm-engine PRIVATE facemuscle::facemuscle Threads::Threads m)
target_compile_options(fm-engine PRIVATE ${FM_WARNINGS})

if(FM_BUILD_TESTS)
  add_test(NAME fm_cxx_smoke COMMAND fm-cxx)
  add_test(NAME fm_engine_smoke COMMAND fm-engine --frames 20 --faces 8)
endif()

# The README's first C example must compile and run as it stands: it is cut out of README.md
# (the first ```c block) at configure time, again whenever README.md changes, and built as any
# other example.
set(fm_readme ${PROJECT_SOURCE_DIR}/README.md)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${fm_readme})
file(READ ${fm_readme} fm_readme_text)
string(FIND "${fm_readme_text}" "```c\n" fm_readme_begin)
if(fm_readme_begin LESS 0)
  message(FATAL_ERROR "README.md has no ```c block: the first C example is missing")
endif()
math(EXPR fm_readme_begin "${fm_readme_begin} + 5")
string(SUBSTRING "${fm_readme_text}" ${fm_readme_begin} -1 fm_readme_text)
string(FIND "${fm_readme_text}" "```" fm_readme_end)
string(SUBSTRING "${fm_readme_text}" 0 ${fm_readme_end} fm_readme_example)
# Written through a copy so that an unchanged example keeps its time stamp (no rebuild).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/readme_example.c.new "${fm_readme_example}")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/readme_example.c.new
  ${CMAKE_CURRENT_BINARY_DIR}/readme_example.c COPYONLY)
add_executable(fm-readme ${CMAKE_CURRENT_BINARY_DIR}/readme_example.c)
target_link_libraries(fm-readme PRIVATE facemuscle::facemuscle)
target_compile_options(fm-readme PRIVATE ${FM_WARNINGS})
if(FM_BUILD_TESTS)
  add_test(NAME fm_readme_example COMMAND fm-readme)
endif()
