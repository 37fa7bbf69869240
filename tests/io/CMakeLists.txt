# io: snapshot series and their XDMF indices (checked by the Python companion check_output.py),
# CSV time series and checkpoints; opening the output in ParaView is a long test.
add_library(plexus_io_test_support STATIC io_test_support.cpp example_run.cpp)
target_link_libraries(plexus_io_test_support PUBLIC plexus::io hdf5::hdf5 GTest::gtest PRIVATE plexus::options)
target_compile_definitions(plexus_io_test_support PRIVATE PLEXUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                          PLEXUS_BINARY_DIR="${PROJECT_BINARY_DIR}")

plexus_test(test_io_series SOURCES test_series.cpp LIBS plexus_io_test_support)
plexus_test(test_io_checkpoint SOURCES test_checkpoint.cpp test_csv.cpp LIBS plexus_io_test_support)
plexus_test(test_io_paraview SOURCES test_paraview.cpp LIBS plexus_io_test_support LABEL long TIMEOUT 600)
