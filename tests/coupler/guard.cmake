# Strangers, forged origins and bounded queues (docs/protocol.md 4.1.1, 3.5, 6): the step loop
# against the in-process transport, the launcher's choice of culprit, and coupler-side
# conformance cases of plexus-conform that only the coupler side has.
if(TARGET plexus-coupler)
  plexus_test(test_strangers SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_strangers.cpp ${PROJECT_SOURCE_DIR}/coupler/src/step_loop.cpp
              LIBS plexus::coupler_scene plexus::transport plexus::io LABEL unit TIMEOUT 30)
endif()
