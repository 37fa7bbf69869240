# The Python spring membrane (python/spring_membrane.py) run in place of plexus-membrane by the
# C++ coupler and fluid (docs/replace_membrane.md).
if(TARGET plexus-coupler AND TARGET plexus-fluid)
  plexus_test(test_python_membrane SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_python_membrane.cpp
              LABEL integration TIMEOUT 60)
  add_dependencies(test_python_membrane plexus plexus-coupler plexus-fluid)
endif()

# Every participant case of plexus-conform against the Python membrane (docs/conformance.md).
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
