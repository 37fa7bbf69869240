# Membrane force evaluation per step, split by term, for 642, 2562 and 10242-node cells.
if(TARGET plexus_membrane)
  add_executable(plexus-bench-membrane ${CMAKE_CURRENT_SOURCE_DIR}/bench_membrane.cpp)
  target_link_libraries(plexus-bench-membrane PRIVATE plexus::membrane plexus::options)
endif()
