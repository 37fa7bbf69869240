# Fluid benchmarks (not tests): lattice Boltzmann throughput against the roofline, and accuracy.
if(TARGET plexus_fluid)
  add_executable(plexus-bench-lbm ${CMAKE_CURRENT_LIST_DIR}/bench_lbm.cpp)
  target_link_libraries(plexus-bench-lbm PRIVATE plexus::fluid plexus::options OpenMP::OpenMP_CXX)
endif()
