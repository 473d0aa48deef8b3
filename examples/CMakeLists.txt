# Small standalone programs, one per concept, linked like any user would link the library.
add_executable(fm-patch muscle_patch.c)
target_link_libraries(fm-patch PRIVATE facemuscle::facemuscle m)
target_compile_options(fm-patch PRIVATE ${FM_WARNINGS})

add_executable(fm-geoface geoface.c)
target_link_libraries(fm-geoface PRIVATE facemuscle::facemuscle)
target_compile_options(fm-geoface PRIVATE ${FM_WARNINGS})

# The README's first command: the built-in face as a wire-frame animation (GIF and PNG key
# frames, written by the dependency-free canvas and image writers beside it).
add_executable(fm-demo demo.c canvas.c image_write.c)
target_link_libraries(fm-demo PRIVATE facemuscle::facemuscle m)
target_compile_options(fm-demo PRIVATE ${FM_WARNINGS})

if(FM_BUILD_TESTS)
  # The demo runs end to end on a small frame and must write its GIF and every key frame.
  add_test(NAME fm_demo_smoke
    COMMAND ${CMAKE_COMMAND} -DDEMO=$<TARGET_FILE:fm-demo> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/smoke
            -P ${CMAKE_CURRENT_SOURCE_DIR}/demo_smoke.cmake)
endif()
