# Runs fm-demo on a small frame and checks what it says it wrote: a GIF89a and one PNG per step,
# shaded (RGB) key frames, then with --wire an indexed key frame.
# ARGS (a list) may add options, such as --mesh and --landmarks for a mesh of your own.
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND "${DEMO}" --size 160x90 --fps 5 --expressions neutral,smile,kiss ${ARGS}
                        "${OUT}"
                RESULT_VARIABLE status OUTPUT_VARIABLE said ERROR_VARIABLE complaint)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "fm-demo failed (${status}): ${complaint}")
endif()
file(READ "${OUT}/fm-demo.gif" gif LIMIT 6 HEX)
if(NOT gif STREQUAL "474946383961") # GIF89a
  message(FATAL_ERROR "fm-demo.gif does not start with GIF89a")
endif()
foreach(key landmarks key-01-neutral key-02-smile key-03-kiss)
  file(READ "${OUT}/${key}.png" png LIMIT 8 HEX)
  if(NOT png STREQUAL "89504e470d0a1a0a")
    message(FATAL_ERROR "${key}.png is not a PNG")
  endif()
  # The colour type (IHDR byte 25): RGB (2) for the shaded key frames, indexed (3) for the
  # landmarks' wire frame.
  file(READ "${OUT}/${key}.png" colour_type OFFSET 25 LIMIT 1 HEX)
  set(want "02")
  if(key STREQUAL "landmarks")
    set(want "03")
  endif()
  if(NOT colour_type STREQUAL want)
    message(FATAL_ERROR "${key}.png has PNG colour type ${colour_type}, not ${want}")
  endif()
  string(FIND "${said}" "${key}.png" at)
  if(at LESS 0)
    message(FATAL_ERROR "fm-demo did not say it wrote ${key}.png: ${said}")
  endif()
endforeach()

# --wire: the wire frames, indexed PNGs.
execute_process(COMMAND "${DEMO}" --size 160x90 --fps 5 --expressions smile --wire ${ARGS}
                        "${OUT}/wire"
                RESULT_VARIABLE status OUTPUT_VARIABLE said ERROR_VARIABLE complaint)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "fm-demo --wire failed (${status}): ${complaint}")
endif()
file(READ "${OUT}/wire/key-01-smile.png" colour_type OFFSET 25 LIMIT 1 HEX)
if(NOT colour_type STREQUAL "03")
  message(FATAL_ERROR "fm-demo --wire wrote key-01-smile.png of colour type ${colour_type}")
endif()
