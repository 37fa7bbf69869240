plexus_test(test_scene_corpus SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_scene_corpus.cpp LIBS plexus::common
            LABEL unit TIMEOUT 120)
add_dependencies(test_scene_corpus plexus)
