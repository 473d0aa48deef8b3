# The facemuscle command-line tool (docs/tool.md). Linked to the static library, so that the
# installed program needs no run path and no libfacemuscle.so beside it. Its pictures come from
# the examples' dependency-free drawing code (wire-frame views, PNG and GIF writers), compiled in
# by path, as is what it shares with fm-say (cli.c: arguments, output files, ffmpeg);
# `facemuscle say` also uses the examples' espeak-ng code when libespeak-ng is found, and
# `facemuscle sync` their PocketSphinx listener (listen.c) when PocketSphinx is found.
set(fm_examples ${PROJECT_SOURCE_DIR}/examples)
add_executable(facemuscle-tool
  facemuscle.c face_source.c output.c picture.c file_kind.c landmarks.c emit.c
  info.c render.c animate.c rig.c say.c sync.c check.c bake.c solve.c
  ${fm_examples}/face_view.c ${fm_examples}/canvas.c ${fm_examples}/image_write.c
  ${fm_examples}/cli.c)
set_target_properties(facemuscle-tool PROPERTIES OUTPUT_NAME facemuscle)
target_include_directories(facemuscle-tool PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${fm_examples})
target_compile_definitions(facemuscle-tool PRIVATE _POSIX_C_SOURCE=200809L)
target_link_libraries(facemuscle-tool PRIVATE facemuscle::facemuscle_static)
find_library(FM_TOOL_LIBM m)
if(FM_TOOL_LIBM)
  target_link_libraries(facemuscle-tool PRIVATE m)
endif()
target_compile_options(facemuscle-tool PRIVATE ${FM_WARNINGS})

find_path(FM_ESPEAK_INCLUDE_DIR espeak-ng/speak_lib.h)
find_library(FM_ESPEAK_LIBRARY espeak-ng)
if(FM_ESPEAK_INCLUDE_DIR AND FM_ESPEAK_LIBRARY)
  target_sources(facemuscle-tool PRIVATE ${fm_examples}/speak.c)
  target_include_directories(facemuscle-tool PRIVATE ${FM_ESPEAK_INCLUDE_DIR})
  target_compile_definitions(facemuscle-tool PRIVATE FM_TOOL_ESPEAK)
  target_link_libraries(facemuscle-tool PRIVATE ${FM_ESPEAK_LIBRARY})
  set(FM_TOOL_HAS_ESPEAK 1)
else()
  message(STATUS "libespeak-ng not found: 'facemuscle say' only says it was built without it")
  set(FM_TOOL_HAS_ESPEAK 0)
endif()

# PocketSphinx (libpocketsphinx-dev, pocketsphinx-en-us) for `facemuscle sync`, found as
# examples/CMakeLists.txt finds it; espeak-ng, when there, spells the words its dictionary lacks.
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(FM_TOOL_POCKETSPHINX QUIET pocketsphinx)
endif()
if(FM_TOOL_POCKETSPHINX_FOUND)
  pkg_get_variable(FM_TOOL_POCKETSPHINX_MODELDIR pocketsphinx modeldir)
  target_sources(facemuscle-tool PRIVATE ${fm_examples}/listen.c)
  target_include_directories(facemuscle-tool SYSTEM PRIVATE ${FM_TOOL_POCKETSPHINX_INCLUDE_DIRS})
  target_link_libraries(facemuscle-tool PRIVATE ${FM_TOOL_POCKETSPHINX_LINK_LIBRARIES})
  target_compile_definitions(facemuscle-tool PRIVATE FM_TOOL_LISTEN
    LISTEN_MODEL_DIR="${FM_TOOL_POCKETSPHINX_MODELDIR}/en-us")
  if(FM_TOOL_HAS_ESPEAK)
    target_compile_definitions(facemuscle-tool PRIVATE LISTEN_ESPEAK)
  endif()
  set(FM_TOOL_HAS_LISTEN 1)
else()
  message(STATUS "PocketSphinx not found: 'facemuscle sync' only says it was built without it")
  set(FM_TOOL_HAS_LISTEN 0)
endif()

install(TARGETS facemuscle-tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(FM_BUILD_TESTS)
  # End to end: every subcommand through the built program (tests/tool/test_tool.py), skipped
  # when python3 is absent; the MediaPipe face of the reference data is used when present.
  find_program(FM_TOOL_PYTHON NAMES python3)
  get_filename_component(fm_tool_mediapipe
    "${PROJECT_SOURCE_DIR}/../shared/facedata/mediapipe/canonical_face_model.obj" ABSOLUTE)
  if(CMAKE_CROSSCOMPILING)
    # The suite runs the program directly, which a cross build cannot.
    message(STATUS "a cross build: the tool's end-to-end test is skipped")
  elseif(FM_TOOL_PYTHON)
    add_test(NAME tool_end_to_end
      COMMAND ${FM_TOOL_PYTHON} ${PROJECT_SOURCE_DIR}/tests/tool/test_tool.py)
    set_tests_properties(tool_end_to_end PROPERTIES
      ENVIRONMENT "FACEMUSCLE_TOOL=$<TARGET_FILE:facemuscle-tool>;\
FACEMUSCLE_TOOL_ESPEAK=${FM_TOOL_HAS_ESPEAK};FACEMUSCLE_TOOL_LISTEN=${FM_TOOL_HAS_LISTEN};\
FACEMUSCLE_MEDIAPIPE=${fm_tool_mediapipe};\
PYTHONDONTWRITEBYTECODE=1"
      SKIP_RETURN_CODE 77)
  else()
    add_test(NAME tool_end_to_end COMMAND ${CMAKE_COMMAND} -E echo "SKIP: no python3")
    set_tests_properties(tool_end_to_end PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP: no python3")
  endif()
endif()
