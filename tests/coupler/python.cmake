# The Python spring membrane (python/spring_membrane.py) run in place of plexus-membrane by the
# C++ coupler and fluid (docs/replace_membrane.md).
if(TARGET plexus-coupler AND TARGET plexus-fluid)
  plexus_test(test_python_membrane SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_python_membrane.cpp
              LABEL integration TIMEOUT 60)
  add_dependencies(test_python_membrane plexus plexus-coupler plexus-fluid)
endif()

# The participant cases of protocol 1.1 of plexus-conform against the Python spring membrane (docs/conformance.md;
# the independent membrane below takes all of them).
if(TARGET plexus-conform)
  foreach(c IN ITEMS handshake-ok version-major-refused version-minor-accepted wrong-session unknown-type
                     truncated-frame oversized-frame out-of-order-sequence peer-killed peer-frozen
                     peer-never-connects abort-propagation clean-bye streamed-steps)
    add_test(NAME conform_python_membrane_${c}
             COMMAND plexus-conform participant --program ${PROJECT_SOURCE_DIR}/python/spring_membrane.py
                     --role membrane/0 --scene ${CMAKE_CURRENT_LIST_DIR}/scenes/python_shear.toml --case ${c})
    set_tests_properties(conform_python_membrane_${c}
                         PROPERTIES LABELS integration TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL ")
  endforeach()
endif()

# The independent membrane (python/independent_membrane.py), written from the protocol documents
# alone (docs/replace_membrane.md, "An independent participant"): every participant case of
# plexus-conform, and its own codec against the golden files.
if(TARGET plexus-conform)
  foreach(c IN ITEMS handshake-ok version-major-refused version-minor-accepted streamed-steps exchange-interval
                     wrong-session unknown-type truncated-frame oversized-frame out-of-order-sequence peer-killed
                     peer-frozen peer-never-connects abort-propagation clean-bye curve-unknown-key-refused
                     traversal-names bad-reference-mesh unknown-section session-zero non-finite-data
                     short-node-array long-node-array)
    add_test(NAME conform_independent_membrane_${c}
             COMMAND plexus-conform participant --program ${PROJECT_SOURCE_DIR}/python/independent_membrane.py
                     --role membrane/0 --scene ${CMAKE_CURRENT_LIST_DIR}/scenes/conform_membrane.toml --case ${c})
    set_tests_properties(conform_independent_membrane_${c}
                         PROPERTIES LABELS integration TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL ")
  endforeach()
endif()
add_test(NAME independent_membrane_codec
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/protocol/test_independent_codec.py)
set_tests_properties(independent_membrane_codec PROPERTIES LABELS unit TIMEOUT 30)
add_test(NAME independent_membrane_run
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/protocol/test_independent_membrane_run.py)
set_tests_properties(independent_membrane_run PROPERTIES LABELS integration TIMEOUT 60)
