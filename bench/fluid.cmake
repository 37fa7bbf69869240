# Fluid benchmarks (not tests): lattice Boltzmann throughput against the roofline, and accuracy.
if(TARGET plexus_fluid)
  add_executable(plexus-bench-lbm ${CMAKE_CURRENT_LIST_DIR}/bench_lbm.cpp)
  target_link_libraries(plexus-bench-lbm PRIVATE plexus::fluid plexus::options OpenMP::OpenMP_CXX)
endif()
# The fluid on MPI ranks against OpenMP threads (bench/ranks.sh), with PLEXUS_MPI.
if(TARGET plexus_fluid_mpi)
  add_executable(plexus-bench-lbm-ranks ${CMAKE_CURRENT_LIST_DIR}/bench_lbm_ranks.cpp)
  target_link_libraries(plexus-bench-lbm-ranks PRIVATE plexus::fluid_mpi plexus::options OpenMP::OpenMP_CXX)
endif()
