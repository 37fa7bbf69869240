# Lattice Boltzmann core: lattices, collision, boundaries, stability (fluid/src/lbm_*.cpp).
plexus_test(test_lbm_channel SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_lbm_channel.cpp LIBS plexus::fluid
            LABEL unit TIMEOUT 120)
plexus_test(test_lbm_flows SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_lbm_flows.cpp LIBS plexus::fluid
            LABEL unit TIMEOUT 120)
plexus_test(test_lbm_conservation SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_lbm_conservation.cpp LIBS plexus::fluid
            LABEL unit TIMEOUT 120)
plexus_test(test_lbm_sweep SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_lbm_sweep.cpp LIBS plexus::fluid
            LABEL unit TIMEOUT 60)
plexus_test(test_lbm_storage SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_lbm_storage.cpp LIBS plexus::fluid
            LABEL unit TIMEOUT 120)
