# Small standalone programs, one per concept, linked like any user would link the library.
add_executable(fm-patch muscle_patch.c)
target_link_libraries(fm-patch PRIVATE facemuscle::facemuscle m)
target_compile_options(fm-patch PRIVATE ${FM_WARNINGS})

add_executable(fm-geoface geoface.c)
target_link_libraries(fm-geoface PRIVATE facemuscle::facemuscle)
target_compile_options(fm-geoface PRIVATE ${FM_WARNINGS})
