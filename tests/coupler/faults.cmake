# Faults of coupled runs through `plexus run`: participants killed or frozen mid-run, the
# coupler frozen, an unstable flow; and CURVE between the real programs.
plexus_test(test_faults SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_faults.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 60)
add_dependencies(test_faults ${PLEXUS_COUPLED_PROGRAMS})
