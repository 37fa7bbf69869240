# plexus run --restart refuses a tampered checkpoint before any process starts (issue 12).
# Uses the coupled-run helpers of coupled.cmake (included before this file: the parts are globbed in order).
plexus_test(test_restart_tampered SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_restart_tampered.cpp ${CMAKE_CURRENT_LIST_DIR}/png_writer.cpp
            LIBS plexus_coupled_test_support plexus::io plexus::fluid LABEL integration TIMEOUT 120)
add_dependencies(test_restart_tampered plexus plexus-coupler plexus-fluid plexus-membrane)
