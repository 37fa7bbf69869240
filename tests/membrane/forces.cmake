# Membrane forces, dynamics and the optical-tweezers validation.
plexus_test(test_membrane_forces
            SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_forces.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_skalak.cpp
                    ${CMAKE_CURRENT_SOURCE_DIR}/test_dynamics.cpp
            LIBS plexus::membrane LABEL unit TIMEOUT 60)
