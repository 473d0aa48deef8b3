# Runs fm-demo on a small frame and checks what it says it wrote: a GIF89a and one PNG per step.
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
  string(FIND "${said}" "${key}.png" at)
  if(at LESS 0)
    message(FATAL_ERROR "fm-demo did not say it wrote ${key}.png: ${said}")
  endif()
endforeach()
