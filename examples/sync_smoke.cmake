# Runs fm-sync on a sentence fm-say speaks (espeak-ng) into speech.wav, with the transcript and
# without, and checks what it wrote: phonemes.tsv (read back by fm-sync itself with
# fm_track_load), rhubarb.tsv and rhubarb.json, the frames and, when ffmpeg was found (FFMPEG),
# a non-empty sync.mp4; then the same WAV as 44.1 kHz stereo float (made by ffmpeg), a file
# that is no WAV, and bad usage. Skipped without fm-say (no espeak-ng to speak the WAV).
if(NOT SAY)
  message("SKIP: fm-say was not built (no libespeak-ng), so there is no speech to listen to")
  return()
endif()
file(REMOVE_RECURSE "${OUT}")
file(MAKE_DIRECTORY "${OUT}")
set(sentence "Maybe my brother will bring a map of Paris.")
execute_process(COMMAND "${SAY}" --no-video "${sentence}" "${OUT}/say"
                RESULT_VARIABLE status OUTPUT_QUIET ERROR_VARIABLE complaint)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "fm-say could not make the WAV (${status}): ${complaint}")
endif()
set(wav "${OUT}/say/speech.wav")

# Checks one run's folder: every file there, the phonemes plausible for the sentence, the
# Rhubarb cues from 0 (rest, or speech from the first sample) to a final rest.
function(check_outputs folder video)
  file(STRINGS "${folder}/phonemes.tsv" lines REGEX "^[0-9]")
  list(LENGTH lines phonemes)
  if(phonemes LESS 15)
    message(FATAL_ERROR "${folder}/phonemes.tsv has ${phonemes} phoneme lines, expected 15+")
  endif()
  file(STRINGS "${folder}/rhubarb.tsv" cues)
  list(GET cues 0 first)
  list(GET cues -1 last)
  if(NOT first MATCHES "^0\\.00\t[A-HX]$" OR NOT last MATCHES "^[0-9]+\\.[0-9][0-9]\tX$")
    message(FATAL_ERROR "${folder}/rhubarb.tsv does not start at 0 and end at rest: ${cues}")
  endif()
  if(NOT cues MATCHES "\tA")
    message(FATAL_ERROR "${folder}/rhubarb.tsv never closes the lips (A) for M B P: ${cues}")
  endif()
  file(READ "${folder}/rhubarb.json" json)
  if(NOT json MATCHES "\"soundFile\"" OR NOT json MATCHES "\"duration\"" OR
     NOT json MATCHES "\"mouthCues\"" OR NOT json MATCHES "\"value\": \"A\"")
    message(FATAL_ERROR "${folder}/rhubarb.json is not Rhubarb's JSON: ${json}")
  endif()
  if(video)
    file(GLOB frames "${folder}/frame-*.png")
    list(LENGTH frames frame_count)
    if(frame_count LESS 20) # over 2 s at 10 fps
      message(FATAL_ERROR "only ${frame_count} frame PNGs in ${folder}")
    endif()
    if(FFMPEG)
      file(SIZE "${folder}/sync.mp4" mp4_size)
      if(NOT mp4_size GREATER 0)
        message(FATAL_ERROR "ffmpeg is at ${FFMPEG} but ${folder}/sync.mp4 is missing or empty")
      endif()
    endif()
  endif()
endfunction()

function(run_sync folder video)
  execute_process(COMMAND "${SYNC}" ${ARGN} -o "${folder}" --fps 10 --size 160x90
                  RESULT_VARIABLE status OUTPUT_VARIABLE said ERROR_VARIABLE complaint)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "fm-sync ${ARGN} failed (${status}): ${complaint}")
  endif()
  message(STATUS "fm-sync ${ARGN} said:\n${said}${complaint}")
  if(NOT said MATCHES "reads them all back")
    message(FATAL_ERROR "fm-sync did not read phonemes.tsv back: ${said}")
  endif()
  check_outputs("${folder}" ${video})
endfunction()

run_sync("${OUT}/aligned" 1 "${wav}" --text "${sentence}")
run_sync("${OUT}/recognised" 0 "${wav}" --no-video)
run_sync("${OUT}/streamed" 0 "${wav}" --no-video --stream)
file(WRITE "${OUT}/dialog.txt" "${sentence}\n")
run_sync("${OUT}/dialog" 0 "${wav}" --no-video --dialog "${OUT}/dialog.txt")

# The same speech at another rate, in stereo, as 32-bit floats.
if(FFMPEG)
  execute_process(COMMAND "${FFMPEG}" -v error -y -i "${wav}" -ar 44100 -ac 2 -c:a pcm_f32le
                          "${OUT}/stereo.wav" RESULT_VARIABLE status)
  if(status EQUAL 0)
    run_sync("${OUT}/stereo" 0 "${OUT}/stereo.wav" --no-video --text "${sentence}")
  endif()
endif()

# Failures: a file that is not a WAV (the library's message, naming the file) and bad usage.
file(WRITE "${OUT}/not.wav" "this is text, not RIFF")
execute_process(COMMAND "${SYNC}" "${OUT}/not.wav" -o "${OUT}/bad" --no-video
                RESULT_VARIABLE status OUTPUT_QUIET ERROR_VARIABLE complaint)
if(NOT status EQUAL 1 OR NOT complaint MATCHES "not.wav")
  message(FATAL_ERROR "fm-sync on a text file gave ${status}, '${complaint}'; expected 1 naming it")
endif()
foreach(bad "" "--fps;0;${wav}" "--size;10x10;${wav}" "--bogus;${wav}" "${wav};${wav}"
            "--text;a;--dialog;f;${wav}" "--stream;--text;a;${wav}" "--text")
  execute_process(COMMAND "${SYNC}" ${bad} RESULT_VARIABLE status
                  OUTPUT_QUIET ERROR_VARIABLE complaint)
  if(NOT status EQUAL 2 OR complaint STREQUAL "")
    message(FATAL_ERROR "fm-sync ${bad} gave status ${status} and said '${complaint}'; expected 2 "
                        "and a message")
  endif()
endforeach()
