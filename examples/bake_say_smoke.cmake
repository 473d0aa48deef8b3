# Runs fm-bake --say on a short sentence and checks what it wrote: a GLB whose JSON chunk has an
# animation sampled over the spoken line, and the line's audio as RIFF/WAVE. Giving both --say
# and --track is bad usage (2).
file(MAKE_DIRECTORY "${OUT}")
set(glb "${OUT}/said.glb")
set(wav "${OUT}/said.wav")
file(REMOVE "${glb}" "${wav}")
execute_process(COMMAND "${BAKE}" --targets visemes --say "Peter picked a map." --wav "${wav}"
                        "${glb}"
                RESULT_VARIABLE status ERROR_VARIABLE complaint)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "fm-bake --say failed (${status}): ${complaint}")
endif()
file(READ "${glb}" magic LIMIT 4 HEX)
if(NOT magic STREQUAL "676c5446") # glTF
  message(FATAL_ERROR "said.glb does not start with glTF")
endif()
# The JSON chunk follows the 12-byte header and the chunk's own 8 bytes.
file(READ "${glb}" json OFFSET 20 LIMIT 60000)
foreach(member "\"animations\"" "\"weights\"" "\"targetNames\"")
  string(FIND "${json}" "${member}" at)
  if(at LESS 0)
    message(FATAL_ERROR "said.glb's JSON has no ${member}")
  endif()
endforeach()
file(READ "${wav}" riff LIMIT 4 HEX)
file(SIZE "${wav}" wav_size)
if(NOT riff STREQUAL "52494646" OR wav_size LESS 22050)
  message(FATAL_ERROR "said.wav is not a RIFF file of a spoken line (${wav_size} bytes)")
endif()
execute_process(COMMAND "${BAKE}" --say "Hi" --track none.tsv "${glb}"
                RESULT_VARIABLE status ERROR_QUIET)
if(NOT status EQUAL 2)
  message(FATAL_ERROR "fm-bake --say with --track gave ${status}, expected 2")
endif()
message(STATUS "fm-bake --say wrote said.glb and said.wav (${wav_size} bytes)")
