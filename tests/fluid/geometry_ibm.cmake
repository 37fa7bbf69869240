# Geometry generators, inlet profile, mask images and the immersed boundary.
plexus_test(test_ibm SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_ibm.cpp LIBS plexus::fluid)
