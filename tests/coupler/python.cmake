# The Python spring membrane (python/spring_membrane.py) run in place of plexus-membrane by the
# C++ coupler and fluid (docs/replace_membrane.md).
if(TARGET plexus-coupler AND TARGET plexus-fluid)
  plexus_test(test_python_membrane SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_python_membrane.cpp
              LABEL integration TIMEOUT 60)
  add_dependencies(test_python_membrane plexus-coupler plexus-fluid)
endif()
