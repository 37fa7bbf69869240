plexus_test(test_tweezers_scene SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_tweezers_scene.cpp LIBS plexus::membrane
            LABEL integration TIMEOUT 120)
add_dependencies(test_tweezers_scene plexus plexus-coupler plexus-membrane)
