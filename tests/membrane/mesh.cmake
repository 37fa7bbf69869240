plexus_test(test_membrane_topology SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_topology.cpp LIBS plexus::membrane)
