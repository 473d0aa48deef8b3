# Runs fm-say on a short sentence and checks what it wrote: speech.wav (RIFF/WAVE), phonemes.tsv
# (one line per phoneme, which fm-say reads back with fm_track_load and says so), the frame
# PNGs and, when ffmpeg was found (FFMPEG), a non-empty say.mp4. Bad arguments must fail with 2.
file(REMOVE_RECURSE "${OUT}")
set(video --no-video)
if(FFMPEG)
  set(video)
endif()
execute_process(COMMAND "${SAY}" --fps 15 --size 320x180 --expression smile=0.5 ${video}
                        "Peter picked a map." "${OUT}"
                RESULT_VARIABLE status OUTPUT_VARIABLE said ERROR_VARIABLE complaint)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "fm-say failed (${status}): ${complaint}")
endif()
message(STATUS "fm-say said:\n${said}${complaint}")

file(READ "${OUT}/speech.wav" riff LIMIT 4 HEX)
file(READ "${OUT}/speech.wav" wave OFFSET 8 LIMIT 4 HEX)
if(NOT riff STREQUAL "52494646" OR NOT wave STREQUAL "57415645") # RIFF, WAVE
  message(FATAL_ERROR "speech.wav does not start with RIFF....WAVE")
endif()
file(SIZE "${OUT}/speech.wav" wav_size)
if(wav_size LESS 22050) # a sentence is well over half a second at 22050 Hz, 2 bytes a sample
  message(FATAL_ERROR "speech.wav is only ${wav_size} bytes")
endif()

file(STRINGS "${OUT}/phonemes.tsv" lines REGEX "^[0-9]")
list(LENGTH lines phonemes)
if(phonemes LESS 10)
  message(FATAL_ERROR "phonemes.tsv has ${phonemes} phoneme lines, expected at least 10")
endif()
foreach(p P IY K AE M)
  if(NOT lines MATCHES "\t${p}\t")
    message(FATAL_ERROR "phonemes.tsv has no ${p} in \"Peter picked a map.\": ${lines}")
  endif()
endforeach()
string(FIND "${said}" "reads it back as ${phonemes}," at)
if(at LESS 0)
  message(FATAL_ERROR "fm-say did not say phonemes.tsv reads back as ${phonemes} phonemes")
endif()
string(FIND "${complaint}" "warning" at)
if(at GREATER_EQUAL 0)
  message(FATAL_ERROR "fm-say warned on plain English: ${complaint}")
endif()

file(GLOB frames "${OUT}/frame-*.png")
list(LENGTH frames frame_count)
if(frame_count LESS 10)
  message(FATAL_ERROR "only ${frame_count} frame PNGs")
endif()
file(READ "${OUT}/frame-00001.png" png LIMIT 8 HEX)
if(NOT png STREQUAL "89504e470d0a1a0a")
  message(FATAL_ERROR "frame-00001.png is not a PNG")
endif()
file(READ "${OUT}/frame-00001.png" colour_type OFFSET 25 LIMIT 1 HEX)
if(NOT colour_type STREQUAL "02")
  message(FATAL_ERROR "frame-00001.png is not a shaded (RGB) frame: colour type ${colour_type}")
endif()
string(FIND "${said}" "(${frame_count} frames, 320x180, 15 fps)" at)
if(at LESS 0)
  message(FATAL_ERROR "fm-say's frame count does not match the ${frame_count} PNGs: ${said}")
endif()

if(FFMPEG)
  if(NOT EXISTS "${OUT}/say.mp4")
    message(FATAL_ERROR "ffmpeg is at ${FFMPEG} but say.mp4 was not written")
  endif()
  file(SIZE "${OUT}/say.mp4" mp4_size)
  if(mp4_size EQUAL 0)
    message(FATAL_ERROR "say.mp4 is empty")
  endif()
endif()

# Bad usage: a message and exit status 2, before anything is spoken.
set(bad_dir "${OUT}/bad")
foreach(bad "--fps;0;hi;${bad_dir}" "--size;10x10;hi;${bad_dir}" "--expression;nosuch;hi;${bad_dir}"
            "--expression;smile=2;hi;${bad_dir}" "--bogus;hi;${bad_dir}" "--no-video"
            "hi;${bad_dir};extra")
  execute_process(COMMAND "${SAY}" ${bad} RESULT_VARIABLE status
                  OUTPUT_QUIET ERROR_VARIABLE complaint)
  if(NOT status EQUAL 2 OR complaint STREQUAL "")
    message(FATAL_ERROR "fm-say ${bad} gave status ${status} and said '${complaint}'; expected 2 "
                        "and a message")
  endif()
endforeach()
