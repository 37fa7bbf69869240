# The coupled capsule scene through the three processes (configs/capsule_shear.toml): physics
# bounds, checkpoint/restart bit-identity, and the coupler on a separate network namespace.
add_library(plexus_coupled_test_support STATIC ${CMAKE_CURRENT_LIST_DIR}/test_coupled_support.cpp)
target_link_libraries(plexus_coupled_test_support PUBLIC hdf5::hdf5 tomlplusplus::tomlplusplus PRIVATE plexus::options)
target_compile_definitions(plexus_coupled_test_support PRIVATE PLEXUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                               PLEXUS_BINARY_DIR="${PROJECT_BINARY_DIR}")
set(PLEXUS_COUPLED_PROGRAMS plexus plexus-coupler plexus-fluid plexus-membrane)

plexus_test(test_coupled SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_coupled.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 120)
add_dependencies(test_coupled ${PLEXUS_COUPLED_PROGRAMS})

# Needs root and iproute2 (skips with the reason otherwise); with PLEXUS_MPI also the fluid on 2 ranks in 2 namespaces.
plexus_test(test_netns SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_netns.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 120)
add_dependencies(test_netns ${PLEXUS_COUPLED_PROGRAMS})
if(PLEXUS_MPI)  # the fluid as 2 MPI ranks on two of the nodes
  target_compile_definitions(test_netns PRIVATE PLEXUS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()

# A capsule pressed onto a pillar between close walls, with and without cell-wall repulsion.
plexus_test(test_contact_coupled SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_contact.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 120)
add_dependencies(test_contact_coupled ${PLEXUS_COUPLED_PROGRAMS})

# A capsule a hundred times stiffer in area than in shear: the implicit update against explicit Euler at a small step.
plexus_test(test_stiff_coupled SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_stiff.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 300)
add_dependencies(test_stiff_coupled ${PLEXUS_COUPLED_PROGRAMS})

# plexus run --spin-up FILE: the same fluid reuses a developed flow, another is refused.
plexus_test(test_spin_up_reuse SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_spin_up_reuse.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 200)
add_dependencies(test_spin_up_reuse ${PLEXUS_COUPLED_PROGRAMS})
target_compile_definitions(test_spin_up_reuse PRIVATE PLEXUS_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The seed's stiff cell next to a wall: the flow stays the flow at mesh edge ~dx; plexus check warns otherwise.
plexus_test(test_stiff_wall SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_stiff_wall.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 300)
add_dependencies(test_stiff_wall ${PLEXUS_COUPLED_PROGRAMS})
if(PLEXUS_MPI)  # the held-cell restart on 2 fluid ranks
  target_compile_definitions(test_stiff_wall PRIVATE PLEXUS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()

# The explicit membrane update's limit (the explicit step number): refused above and blows up; runs below.
plexus_test(test_explicit_limit SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_explicit_limit.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 300)
add_dependencies(test_explicit_limit ${PLEXUS_COUPLED_PROGRAMS})

# Exchanging with the membranes every k fluid steps: fluid alone bit-identical, a capsule against k = 1, the check's choice.
plexus_test(test_exchange_interval SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_exchange_interval.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 300)
add_dependencies(test_exchange_interval ${PLEXUS_COUPLED_PROGRAMS})
