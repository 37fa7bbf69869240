# Benchmarks, one .cmake file per component (fluid.cmake, membrane.cmake, coupling.cmake).
# Not part of the test suite: run them with ./setup.sh bench (bench/run_all.sh).
file(GLOB PLEXUS_BENCH_PARTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part IN LISTS PLEXUS_BENCH_PARTS)
  include(${part})
endforeach()
