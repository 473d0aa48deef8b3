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

# libfacemuscle from C++17: the C header used directly, with RAII wrappers of the example's own.
enable_language(CXX)
add_executable(fm-cxx cxx_face.cpp)
set_target_properties(fm-cxx PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
target_link_libraries(fm-cxx PRIVATE facemuscle::facemuscle)
target_compile_options(fm-cxx PRIVATE ${FM_CXX_WARNINGS})

# An engine's frame loop: one shared rig, many faces, worker threads, a counting allocator.
find_package(Threads REQUIRED)
add_executable(fm-engine engine.c)
target_link_libraries(fm-engine PRIVATE facemuscle::facemuscle Threads::Threads m)
target_compile_options(fm-engine PRIVATE ${FM_WARNINGS})

if(FM_BUILD_TESTS)
  add_test(NAME fm_cxx_smoke COMMAND fm-cxx)
  add_test(NAME fm_engine_smoke COMMAND fm-engine --frames 20 --faces 8)
endif()
