# Decomposition of the fluid bricks over ranks and the halo plan, without MPI (fluid/partition.hpp).
plexus_test(test_partition SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_partition.cpp LIBS plexus::fluid
            LABEL unit TIMEOUT 60)
