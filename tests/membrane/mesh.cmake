plexus_test(test_membrane_topology SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_topology.cpp LIBS plexus::membrane)
plexus_test(test_membrane_generators SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_generators.cpp LIBS plexus::membrane)
plexus_test(test_membrane_measures SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_measures.cpp LIBS plexus::membrane)
plexus_test(test_membrane_mesh_io SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_mesh_io.cpp LIBS plexus::membrane)
