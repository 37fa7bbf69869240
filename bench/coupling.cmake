# Coupling overhead per step (coupler loop + ZeroMQ, ipc and tcp) against the compute time of the
# fluid (1e5 and 1e6 cells) and the membranes (1 and 10 cells of 2562 nodes).
if(TARGET plexus_fluid AND TARGET plexus_membrane AND TARGET plexus-coupler)
  add_executable(plexus-bench-coupling ${CMAKE_CURRENT_SOURCE_DIR}/bench_coupling.cpp
                 ${PROJECT_SOURCE_DIR}/coupler/src/step_loop.cpp)
  target_link_libraries(plexus-bench-coupling PRIVATE plexus::coupler_scene plexus::participant plexus::io
                        plexus::fluid plexus::membrane plexus::options)
endif()
