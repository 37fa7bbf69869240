# io: snapshot series and their XDMF indices (checked by the Python companion check_output.py),
# CSV time series and checkpoints; opening the output in ParaView is a long test.
add_library(plexus_io_test_support STATIC io_test_support.cpp example_run.cpp)
target_link_libraries(plexus_io_test_support PUBLIC plexus::io hdf5::hdf5 GTest::gtest PRIVATE plexus::options)
target_compile_definitions(plexus_io_test_support PRIVATE PLEXUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                          PLEXUS_BINARY_DIR="${PROJECT_BINARY_DIR}")

plexus_test(test_io_series SOURCES test_series.cpp LIBS plexus_io_test_support)
plexus_test(test_io_checkpoint SOURCES test_checkpoint.cpp test_csv.cpp LIBS plexus_io_test_support)
# Checkpoint manifests and the restart's verification: tampered checkpoints are refused (issue 12).
plexus_test(test_io_manifest SOURCES test_manifest.cpp LIBS plexus_io_test_support TIMEOUT 30)
plexus_test(test_io_paraview SOURCES test_paraview.cpp LIBS plexus_io_test_support LABEL long TIMEOUT 600)

# scripts/plot_frames.py on a synthetic run directory it writes itself (docs/output.md, "Pictures");
# exit 77 = skipped (no numpy, h5py or matplotlib for /usr/bin/python3).
add_test(NAME python_plot_frames COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_frames.py)
set_tests_properties(python_plot_frames PROPERTIES LABELS integration TIMEOUT 60 SKIP_RETURN_CODE 77
                     FAIL_REGULAR_EXPRESSION "FAIL ")
