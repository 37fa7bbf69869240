plexus_test(test_protocol_codec SOURCES test_codec.cpp LIBS plexus::protocol LABEL unit TIMEOUT 30)
target_include_directories(test_protocol_codec PRIVATE ${PROJECT_SOURCE_DIR}/coupler/protocol/tools)

plexus_test(test_protocol_transport SOURCES test_transport.cpp LIBS plexus::transport LABEL unit TIMEOUT 30)

# The Python codec decodes and re-encodes every golden file; exit 77 = skipped (no numpy/pyzmq).
add_test(NAME python_protocol_codec
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_python_codec.py ${CMAKE_CURRENT_SOURCE_DIR}/golden)
set_tests_properties(python_protocol_codec PROPERTIES LABELS unit TIMEOUT 30 SKIP_RETURN_CODE 77
                     ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python")
